import sys

from voxsinter.workflow.cli import main

sys.exit(main())
