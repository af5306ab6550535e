#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs every test: the C++ gtest suite through CTest,
# then the Python suite through pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
# One Release build of the core for the Python module, the demo and the gtest suite: pip's, in
# build/<wheel tag>/ (pyproject.toml's build-dir), with the tests added (setup.sh --with-tests).
bash scripts/setup.sh --with-tests
tree=$(ls -td build/cp*/ 2>/dev/null | while read -r d; do
  [ -f "$d/tests/cpp/CTestTestfile.cmake" ] && echo "$d" && break; done)
if [ -z "$tree" ]; then
  echo "test: no build/<wheel tag>/ with the gtest suite after setup.sh --with-tests" >&2
  exit 1
fi
# Two tests at a time (JOBS), as scripts/sanitize.sh runs the same suite: none of them measures
# time, and CTest's part of CI (221 processes, 27 s of test time one at a time on the last CI
# run) then keeps both cores busy.
ctest --test-dir "$tree" -j "${JOBS:-2}" --output-on-failure
# The demo binary of that build, installed with the package, for the test that compares it with
# the Python entry points (tests/python/test_determinism.py).
export PI2KCCA_DEMO="$PWD/.venv/bin/pi2kcca_demo"
.venv/bin/python -m pytest tests/python
