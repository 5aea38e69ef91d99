"""voxsinter benchmark suite: run with ``python -m benchmarks [--quick]``."""
