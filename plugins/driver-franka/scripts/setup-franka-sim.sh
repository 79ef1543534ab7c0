#!/usr/bin/env bash
# Creates .runtime/franka-sim/venv (at the repository root) with franka-sim 1.1.7, the Franka
# protocol server over MuJoCo that the driver's end-to-end test talks to. Its own venv because it
# pins numpy 1.26.4 and mujoco < 3.3 (the project's MuJoCo is 3.17). Idempotent: does nothing
# when the server's entry point is already installed at that version.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
venv="$root/.runtime/franka-sim/venv"
version="1.1.7"
if [ -x "$venv/bin/run-franka-sim-server" ] \
    && "$venv/bin/python" -c "import importlib.metadata as m, sys; sys.exit(m.version('franka-sim') != '$version')" 2>/dev/null; then
    echo "franka-sim $version ready in $venv"
    exit 0
fi
mkdir -p "$root/.runtime/franka-sim"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "franka-sim==$version"
"$venv/bin/python" -c "import importlib.metadata as m; print('franka-sim', m.version('franka-sim'), 'mujoco', m.version('mujoco'), 'numpy', m.version('numpy'))"
echo "ready: $venv"
