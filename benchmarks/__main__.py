"""``python -m benchmarks``: run the benchmark suite (see :mod:`benchmarks.suite`)."""

import sys

from .suite import main

if __name__ == "__main__":
    sys.exit(main())
