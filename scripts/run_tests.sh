#!/usr/bin/env bash
# Runs the default test suite after setting up the environment, one pytest-xdist worker per core
# (a test file stays on one worker, so that its module fixtures are built once). Extra arguments
# go to pytest, e.g. `scripts/run_tests.sh -m slow` for the long tests, `-n 0` for one process.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"
cd "$ROOT"
exec python -m pytest -n auto --dist loadfile "$@"
