#!/usr/bin/env bash
# Creates .runtime/py/venv (at the repository root) with pyarrow and pandas, for the recorder's
# read-back test. Idempotent: does nothing when both already import.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
venv="$root/.runtime/py/venv"
if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c 'import pyarrow, pandas' 2>/dev/null; then
    echo "pyarrow and pandas ready in $venv"
    exit 0
fi
mkdir -p "$root/.runtime/py"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet pyarrow pandas
"$venv/bin/python" -c 'import pyarrow, pandas; print("pyarrow", pyarrow.__version__, "pandas", pandas.__version__)'
echo "ready: $venv"
