#!/usr/bin/env bash
# Creates (once) the project-local libtorch 2.15 for `tch`: the PyPI torch wheel without its
# dependencies (Rust needs only libtorch_cpu, which links libcudart and libcupti), plus those two
# NVIDIA runtime wheels. About 1.2 GB installed. Idempotent: a complete install is left alone.
# Build with LIBTORCH=.runtime/torch/lib/python3.X/site-packages/torch (.cargo/config.toml
# points there through the `.runtime/libtorch` link this script makes).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
venv="$root/.runtime/torch"
link="$root/.runtime/libtorch"
want="2.15.0"
if [ -f "$link/lib/libtorch_cpu.so" ] && [ -f "$venv/.complete-$want" ]; then
    echo "libtorch $want already in $link"
    exit 0
fi
mkdir -p "$root/.runtime"
rm -rf "$venv" "$link"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-deps \
    "torch==$want" "nvidia-cuda-runtime==13.2.86" "nvidia-cuda-cupti==13.2.86"
site="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
[ -f "$site/torch/lib/libtorch_cpu.so" ] || { echo "error: $site/torch/lib/libtorch_cpu.so missing after install" >&2; exit 1; }
# The libraries find the nvidia ones by relative path, so the link names the real folder.
ln -s "$site/torch" "$link"
touch "$venv/.complete-$want"
echo "libtorch $want in $link"
