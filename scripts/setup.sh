#!/usr/bin/env bash
# Sets up a fresh Debian/Ubuntu machine for pi2kcca: the system packages (compiler, CMake,
# Ninja, Eigen, orocos KDL, urdfdom, nlohmann-json, toml++, GoogleTest, Python venv), then a
# virtual environment .venv/ with the pi2kcca package built from this checkout and the Python
# dependencies of `pi2kcca reproduce` and the rest of the package (numpy, matplotlib, Pillow,
# tqdm; pybind11 and scikit-build-core only inside pip's build).
#
# With --with-tests (scripts/test.sh, CI) it installs the test and Ray extras too (pytest,
# hypothesis, mypy, pycma, MuJoCo, rosbags, imageio-ffmpeg, pybullet, Ray: the libraries the
# tests run against: 66 s more of pip, measured on the shared 2 cores, and about 1 GB more of
# .venv, which scripts/run.sh does not need),
# and the same build compiles the gtest suite, in build/<wheel tag>/, so that the Release core
# is compiled once for everything.
set -euo pipefail
cd "$(dirname "$0")/.."

config=()
target="."
case "${1:-}" in
  "") ;;
  --with-tests) config=(--config-settings=cmake.define.PI2KCCA_WHEEL_TESTS=ON)
                target=".[test,ray]" ;;
  *) echo "setup: unknown argument '$1'; expected none or --with-tests" >&2; exit 2 ;;
esac

APT_PACKAGES=(cmake ninja-build g++ libeigen3-dev liborocos-kdl-dev liburdfdom-dev
              liburdfdom-headers-dev libgtest-dev nlohmann-json3-dev libtomlplusplus-dev
              python3-venv python3-dev)

missing=()
for package in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
    missing+=("$package")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup: installing system packages: ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating the virtual environment .venv with $($PYTHON --version)"
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# One build of the C++ core, for the Python module and the demo binary (.venv/bin/
# pi2kcca_demo); ninja's progress lines are shown, everything else goes to the log, whose end
# is printed if the build fails.
echo "setup: building the C++ core, the Python module and pi2kcca_demo, and installing them"
echo "setup: with the Python dependencies into .venv (3-6 minutes on 2 cores from scratch)"
log=$(mktemp -t pi2kcca-setup.XXXXXX)
set +e
.venv/bin/python -m pip install -v "${config[@]}" "$target" 2>&1 | tee "$log" |
  grep --line-buffered -E '^ *\[[0-9]+/[0-9]+\] ' | sed -u 's/^ */setup:   /'
status=${PIPESTATUS[0]}
set -e
if [ "$status" -ne 0 ]; then
  tail -n 80 "$log" >&2
  echo "setup: the build failed (the whole log: $log)" >&2
  exit "$status"
fi
rm -f "$log"
echo "setup: done"
