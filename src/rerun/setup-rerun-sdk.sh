#!/usr/bin/env bash
# Creates .runtime/rerun/venv (at the repository root) with rerun-sdk 0.36.3: Rerun's Python SDK,
# which turns `tacdiff run --rerun` traces and `tacdiff dataset view` episodes into .rrd
# recordings, and its `rerun` viewer. Its own venv so that its numpy and pyarrow pins never move
# the recorder's read-back venv. Idempotent: does nothing when that version already imports.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$root/.runtime/rerun"
# The physical path: the venv's scripts name their Python by it, and .runtime may be a link.
venv="$(cd "$root/.runtime/rerun" && pwd -P)/venv"
version="0.36.3"
if [ -x "$venv/bin/python" ] \
    && "$venv/bin/python" -c "import importlib.metadata as m, sys; import rerun; sys.exit(m.version('rerun-sdk') != '$version')" 2>/dev/null; then
    echo "rerun-sdk $version ready in $venv"
    exit 0
fi
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "rerun-sdk==$version"
"$venv/bin/python" -c "import importlib.metadata as m; print('rerun-sdk', m.version('rerun-sdk'), 'numpy', m.version('numpy'), 'pyarrow', m.version('pyarrow'))"
echo "ready: $venv"
