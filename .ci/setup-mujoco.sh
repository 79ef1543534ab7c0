#!/usr/bin/env bash
# Installs the MuJoCo 3.17.0 shared library into the project-local folder .runtime/mujoco/
# (a Python venv with the PyPI wheel, plus lib/ with libmujoco.so symlinks) for mujoco-rs 7.0.0.
# Idempotent: a fast no-op when already done. .cargo/config.toml points MUJOCO_DYNAMIC_LINK_DIR
# at .runtime/mujoco/lib; the driver's build script adds an rpath to it.
set -euo pipefail

VERSION=3.17.0
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST="$ROOT/.runtime/mujoco"
VENV="$DEST/venv"
LIB="$DEST/lib"

if [[ -e "$LIB/libmujoco.so.$VERSION" && -e "$LIB/libmujoco.so" ]] \
    && "$VENV/bin/python" -c "import mujoco, sys; sys.exit(mujoco.__version__ != '$VERSION')" 2>/dev/null; then
    echo "mujoco $VERSION already set up: $LIB"
    exit 0
fi

mkdir -p "$DEST"
PY="${PYTHON:-python3}"
if [[ ! -x "$VENV/bin/python" ]]; then
    "$PY" -m venv "$VENV"
fi
"$VENV/bin/pip" install --quiet --disable-pip-version-check "mujoco==$VERSION"

SO="$("$VENV/bin/python" - <<PYEOF
import glob, os, mujoco
d = os.path.dirname(mujoco.__file__)
hits = glob.glob(os.path.join(d, "libmujoco.so.$VERSION"))
print(hits[0] if hits else "")
PYEOF
)"
if [[ -z "$SO" || ! -f "$SO" ]]; then
    echo "error: libmujoco.so.$VERSION not found in the mujoco wheel under $VENV" >&2
    exit 1
fi

mkdir -p "$LIB"
ln -sfn "$SO" "$LIB/libmujoco.so.$VERSION"
ln -sfn "$SO" "$LIB/libmujoco.so"
echo "mujoco $VERSION set up: $LIB"
echo "  library: $SO"
echo "  python:  $VENV/bin/python"
