#!/usr/bin/env bash
# Install the lowest versions that pyproject.toml allows for every direct dependency (uv's
# lowest-direct resolution) in a throw-away venv and run the default test suite there: the
# check behind the declared lower bounds. Third-party deprecation warnings of old releases are
# not errors here (they are in the normal run). Takes about 5 minutes with downloads.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${1:-/tmp/voxsinter-lowest}"
python -m pip install -q uv
uv venv -q --python "$(command -v python3)" "$venv"
VIRTUAL_ENV="$venv" uv pip install -q --resolution lowest-direct -e ".[test,viz,dask,bench]"
"$venv/bin/python" -m pytest -q -p no:cacheprovider -W ignore::DeprecationWarning
