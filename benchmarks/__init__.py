"""voxsinter benchmark suite: ``python -m benchmarks [--quick] [--only NAME ...]`` from the
repository root, or one script with ``python -m benchmarks.bench_<name> [--quick]``.

Importing this package or any of its modules runs nothing; see :mod:`benchmarks._common` for the
modes, the results folders and the naming of result files, and :mod:`benchmarks.suite` for the
summary.
"""
