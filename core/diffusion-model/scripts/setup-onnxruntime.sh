#!/usr/bin/env bash
# Creates (once) the project-local Python environment .runtime/onnx with onnxruntime 1.31.1,
# numpy and onnx, used to run the authors' released graphs for cross-checks. Idempotent: a
# complete environment is left alone.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
venv="$root/.runtime/onnx"
want_ort="1.31.1"
if [ -x "$venv/bin/python" ] && "$venv/bin/python" - "$want_ort" <<'PY' 2>/dev/null
import sys, onnxruntime, numpy, onnx
sys.exit(0 if onnxruntime.__version__ == sys.argv[1] else 1)
PY
then
    echo "onnxruntime $want_ort already in $venv"
    exit 0
fi
mkdir -p "$root/.runtime"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "onnxruntime==$want_ort" numpy onnx
"$venv/bin/python" -c "import onnxruntime; print('onnxruntime', onnxruntime.__version__, 'in $venv')"
