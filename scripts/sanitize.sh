#!/usr/bin/env bash
# Runs every C++ and Python test with AddressSanitizer and UndefinedBehaviorSanitizer (the CMake
# option PI2KCCA_SANITIZE): one build in build/asan of the C++ core, the gtest suite, the demo
# and the Python module; the C++ tests through CTest, then the Python suite through pytest in
# its own virtual environment .venv-asan. Exits non-zero on any failing test and on any
# sanitizer report, also one in a child process (the CLI's subprocesses, the worker pools,
# Ray's workers).
#
#   bash scripts/setup.sh      # once: the system packages
#   bash scripts/sanitize.sh   # then this; extra arguments go to pytest, e.g. -x -k kcca
#
# The build is Debug at -O1 (CMakeLists.txt): besides the sanitizers, Debug turns on Eigen's
# own assertions (index bounds, matching sizes, and the allocation guard of the
# allocation-free tests, which are no-ops under NDEBUG).
set -euo pipefail
cd "$(dirname "$0")/.."
# The whole script is one block, which bash reads before running it: safe to edit during a run.
{

BUILD_TYPE=Debug
JOBS=${JOBS:-2}
PYTHON=${PYTHON:-python3}
reports="$PWD/build/sanitizer-reports"
rm -rf "$reports"
mkdir -p "$reports"

# A sanitizer stops the process at its first report, with exit status 86. Every ASan report also
# goes to a file build/sanitizer-reports/*.PID, so that one written by any process is seen at the
# end even if the test that started the process only checked that it failed, or a worker pool
# retried its run. (UBSan ignores log_path beside ASan: see the .pth hook below for Python.)
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=86"
asan_options="halt_on_error=1:print_stacktrace=1:exitcode=86:log_path=$reports/asan"

check_reports() {
  local found
  found=$(find "$reports" -type f | sort)
  [ -z "$found" ] && return 0
  for file in $found; do
    echo "=== sanitizer report $file"
    cat "$file"
  done
  echo "sanitize: $(echo "$found" | wc -l) sanitizer report(s) from $1; see above" >&2
  exit 1
}

# --- One build of everything: the core, the gtest suite, the demo and the Python module -------
# The Python module is built in the same CMake tree as the C++ tests (PI2KCCA_BUILD_PYTHON, with
# .venv-asan's interpreter and pybind11), not by pip: the core is then compiled once, not twice.
# .venv-asan gets the package's dependencies from pyproject.toml; the package itself is the
# source tree's python/pi2kcca with the sanitized module beside it, staged in build/asan/python
# and put on .venv-asan's path by a .pth file.
[ -x .venv-asan/bin/python ] || "$PYTHON" -m venv .venv-asan
site=$(.venv-asan/bin/python -c 'import sysconfig; print(sysconfig.get_path("purelib"))')
rm -f "$site/zz_pi2kcca_venv_packages.pth"  # (written below; pip must not see .venv's pi2kcca)
.venv-asan/bin/python -m pip install -q --upgrade pip
# (A pi2kcca installed there by an earlier version of this script would shadow the staged one.)
.venv-asan/bin/python -m pip uninstall -q -y pi2kcca 2>/dev/null || true
# After scripts/test.sh (as in .ci/run) .venv has the same dependencies, installed by
# `setup.sh --with-tests` for the same interpreter: .venv-asan reads them from there (a .pth
# line, after the staged package's, whose .pth sorts first) rather than installing them again,
# and the pip install below then finds them satisfied and adds only what .venv lacks (pybind11,
# which only pip's build environment had). The Release pi2kcca in .venv is never imported: the
# staged package comes first on the path (checked below).
if [ -x .venv/bin/python ] && [ "$(.venv/bin/python -c 'import sys; print(sys.version)')" = \
     "$(.venv-asan/bin/python -c 'import sys; print(sys.version)')" ]; then
  venv_site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_path("purelib"))')
  echo "$venv_site" > "$site/zz_pi2kcca_venv_packages.pth"
fi
.venv-asan/bin/python -c 'import tomllib' 2>/dev/null || .venv-asan/bin/python -m pip install -q tomli
requirements="$PWD/build/asan-requirements.txt"  # (build/ exists: $reports is in it)
.venv-asan/bin/python - "$requirements" <<'PY'
import sys
try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib
project = tomllib.load(open("pyproject.toml", "rb"))
requires = project["build-system"]["requires"] + project["project"]["dependencies"]
for extra in ("test", "ray"):
    requires += project["project"]["optional-dependencies"][extra]
skip = ("scikit-build-core", "pybind11-stubgen")  # not needed: CMake builds, no stubs
open(sys.argv[1], "w").write("".join(r + "\n" for r in requires if not r.startswith(skip)))
PY
.venv-asan/bin/python -m pip install -q -r "$requirements"
echo "sanitize: .venv-asan has the dependencies (after $SECONDS s)"

nice -n 10 cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=$BUILD_TYPE \
  -DPI2KCCA_SANITIZE=ON -DPI2KCCA_BUILD_BENCHMARKS=OFF -DPI2KCCA_BUILD_PYTHON=ON \
  -DPython_EXECUTABLE="$PWD/.venv-asan/bin/python" \
  -Dpybind11_DIR="$(.venv-asan/bin/python -m pybind11 --cmakedir)"
nice -n 10 cmake --build build/asan -j "$JOBS"
echo "sanitize: built (after $SECONDS s)"

# --- C++: the gtest suite and the demo, with the leak checker ---------------------------------
# SANITIZE_CTEST_EXCLUDE (a CTest regex) leaves tests out, e.g. while one is being fixed.
exclude=${SANITIZE_CTEST_EXCLUDE:-'^$'}
# (A UBSan report here fails its test by the exit status; the tests with a pass expression, the
# demo's, would no longer match their expected output.)
ASAN_OPTIONS="$asan_options:detect_leaks=1" nice -n 10 \
  ctest --test-dir build/asan -j "$JOBS" --output-on-failure -E "$exclude" || cpp_failed=1
check_reports "the C++ tests"
[ -z "${cpp_failed:-}" ] || { echo "sanitize: C++ tests failed" >&2; exit 1; }
echo "sanitize: the C++ tests ran clean (after $SECONDS s)"

# --- Python: the package with the sanitized module, in .venv-asan ---------------------------
staged="$PWD/build/asan/python"
rm -rf "$staged"
mkdir -p "$staged"
cp -r python/pi2kcca "$staged/"
rm -f "$staged"/pi2kcca/_core*.so  # a developer's own build, if any
cp build/asan/bindings/_core*.so "$staged/pi2kcca/"
echo "$staged" > "$site/pi2kcca_sanitized.pth"
where=$(.venv-asan/bin/python -c 'import importlib.util as u; print(u.find_spec("pi2kcca").origin)')
if [ "$where" != "$staged/pi2kcca/__init__.py" ]; then
  echo "sanitize: .venv-asan imports pi2kcca from $where, not the staged $staged" >&2
  exit 1
fi

# GCC's UBSan runtime, loaded beside ASan's, hands its log_path to ASan's runtime (they export
# the same function) and keeps printing to stderr, which a test capturing a child's output hides.
# So every Python process of this venv calls UBSan's own copy at start-up (a .pth line runs when
# the interpreter starts; it does nothing without PI2KCCA_UBSAN_LOG_PATH).
hook='import os, ctypes; p = os.environ.get("PI2KCCA_UBSAN_LOG_PATH"); p and '
hook+='ctypes.CDLL("libubsan.so.1").__sanitizer_set_report_path(p.encode())'
echo "$hook" > "$site/pi2kcca_ubsan_log_path.pth"
export PI2KCCA_UBSAN_LOG_PATH="$reports/ubsan"

# (A library with undefined behaviour for the check of the reports below.)
canary="$PWD/build/asan/canary"
mkdir -p "$canary"
echo 'extern "C" long shift(long v) { return v << 62; }' > "$canary/ub.cpp"
g++ -fsanitize=undefined -fno-sanitize-recover=undefined -shared -fPIC "$canary/ub.cpp" \
  -o "$canary/libub.so"

# The interpreter is not instrumented, so the ASan runtime must be loaded before anything else:
# LD_PRELOAD, which every child process inherits. The interpreter and its other extensions
# allocate memory they never free at exit by design, so the leak checker is off here (the C++
# run above has it on).
export LD_PRELOAD
LD_PRELOAD="$(g++ -print-file-name=libasan.so):$(g++ -print-file-name=libubsan.so)"
# Ray's worker processes set their title with Ray's copy of setproctitle, whose spt_setup reads
# past the ends of heap blocks while it looks for the memory of argv and the environment: a
# heap-buffer-overflow in strcmp (seen once, in a Ray worker) that is Ray's, not ours.
suppressions="$PWD/build/asan/python-suppressions.txt"
echo "interceptor_via_fun:spt_setup" > "$suppressions"
export ASAN_OPTIONS="$asan_options:detect_leaks=0:suppressions=$suppressions"
# The tests that compare the C++ demo with Python use the sanitized demo built above.
export PI2KCCA_DEMO="$PWD/build/asan/cpp/pi2kcca_demo"

# First make sure that reports two processes down are caught: a use after free (ASan) and a
# signed shift overflow (UBSan) in a grandchild must each exit 86 and leave a report file.
for kind in asan ubsan; do
  case $kind in
    asan) code='import ctypes; c = ctypes.CDLL(None); c.malloc.restype = ctypes.c_void_p
p = c.malloc(16); c.free(ctypes.c_void_p(p)); ctypes.string_at(p, 16)' ;;
    ubsan) code="import ctypes; ctypes.CDLL('$canary/libub.so').shift(-3)" ;;
  esac
  status=0
  .venv-asan/bin/python -c 'import subprocess, sys
sys.exit(subprocess.run([sys.executable, "-c", sys.argv[1]]).returncode)' "$code" \
    2>/dev/null || status=$?
  if [ "$status" -ne 86 ] || [ -z "$(find "$reports" -name "$kind.*")" ]; then
    echo "sanitize: a $kind error in a grandchild process was not reported (status $status)" >&2
    exit 1
  fi
  rm -f "$reports"/*
done

nice -n 10 .venv-asan/bin/python -m pytest tests/python "$@" || python_failed=1
check_reports "the Python tests"
[ -z "${python_failed:-}" ] || { echo "sanitize: Python tests failed" >&2; exit 1; }
echo "sanitize: the C++ and Python tests ran clean under ASan and UBSan (after $SECONDS s)"
exit 0
}
