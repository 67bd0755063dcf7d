#!/bin/sh
# The fuzz campaign of tests/test_fuzz.py at its full sizes (1500 realistic, 400 extreme examples);
# the test suite runs 300 and 150. About 2 minutes on two quiet cores.
cd "$(dirname "$0")/.." && EOMOPT_FUZZ_FULL=1 exec .venv/bin/pytest -q tests/test_fuzz.py "$@"
