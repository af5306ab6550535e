#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs the main job: the paper's evaluation,
# `pi2kcca reproduce` with its defaults (the six preset tasks, the paper's three and their
# task-space twins, x the four algorithms x 20 repeats x 80 iterations, on all cores). It
# writes results/report.md (Tables 2-5 beside the paper's values), results/figures/,
# results/results.json and the CSV summaries. Arguments are passed on to `pi2kcca reproduce`,
# e.g. `bash scripts/run.sh --resume` after a Ctrl-C. The C++ demo binary is built with the
# Python module, in the same build of the core: .venv/bin/pi2kcca_demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/pi2kcca reproduce "$@"
