#!/usr/bin/env bash
# Runs a demo after setting up the environment: the flagship (the swelling bead of the paper)
# by default, or demos/demo_NAME.py given its NAME, e.g. `scripts/run_demo.sh cracked_bead`.
# Further arguments go to the demo, e.g. `scripts/run_demo.sh --quick`.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"
cd "$ROOT"
demo=swelling_bead
if [[ $# -gt 0 && -f "demos/demo_$1.py" ]]; then
    demo=$1
    shift
fi
exec python "demos/demo_$demo.py" "$@"
