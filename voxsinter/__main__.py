import sys

from voxsinter.cli import main

sys.exit(main())
