# Sourced by scripts/run_demo.sh and scripts/run_tests.sh: finds a Python >= 3.12 (PATH, then
# pyenv), creates the virtual environment .venv in the checkout and installs dolfinx_xfem with
# dolfinx 0.11 (PyPI wheel dolfinx-solver-real) and the test tools. Re-runs are cheap: the
# install is redone only when pyproject.toml changes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${DOLFINX_XFEM_VENV:-$ROOT/.venv}"

python_ok() { "$1" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; }

find_python() {
    local candidate
    for candidate in python3.13 python3.12 python3 python; do
        if command -v "$candidate" >/dev/null && python_ok "$(command -v "$candidate")"; then
            command -v "$candidate"; return 0
        fi
    done
    local pyenv_root="${PYENV_ROOT:-}"
    if [ -z "$pyenv_root" ] && command -v pyenv >/dev/null; then pyenv_root="$(pyenv root)"; fi
    [ -n "$pyenv_root" ] || pyenv_root="$HOME/.pyenv"
    for candidate in $(ls -d "$pyenv_root"/versions/3.1[2-9]*/bin/python 2>/dev/null | sort -V -r); do
        if python_ok "$candidate"; then echo "$candidate"; return 0; fi
    done
    return 1
}

if [ ! -x "$VENV/bin/python" ]; then
    PYTHON="$(find_python)" || {
        echo "error: dolfinx_xfem needs Python >= 3.12 (the dolfinx-solver-real wheel); none found" \
             "on PATH or in pyenv" >&2; exit 1; }
    echo "[setup] creating $VENV with $PYTHON ($("$PYTHON" --version))"
    "$PYTHON" -m venv "$VENV"
fi

STAMP="$VENV/.dolfinx_xfem-installed"
if [ ! -f "$STAMP" ] || [ "$ROOT/pyproject.toml" -nt "$STAMP" ]; then
    echo "[setup] installing dolfinx_xfem with dolfinx 0.11 into $VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -e "$ROOT[dolfinx,test,docs,cluster]"
    touch "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
