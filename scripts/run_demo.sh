#!/usr/bin/env bash
# Runs the flagship demo (the swelling bead of the paper) after setting up the environment.
# Extra arguments go to the demo, e.g. `scripts/run_demo.sh --quick`.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"
cd "$ROOT"
exec python demos/demo_swelling_bead.py "$@"
