#!/usr/bin/env bash
# Runs the default test suite after setting up the environment. Extra arguments go to pytest,
# e.g. `scripts/run_tests.sh -m slow` for the long tests.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"
cd "$ROOT"
exec python -m pytest "$@"
