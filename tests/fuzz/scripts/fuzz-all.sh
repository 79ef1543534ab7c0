#!/usr/bin/env bash
# Fuzzes targets one after another (one libFuzzer process at a time), then minimises each corpus:
#   tests/fuzz/scripts/fuzz-all.sh SECONDS [TARGET...]     (default: every target)
# Build first: cargo +nightly fuzz build --fuzz-dir tests/fuzz/libfuzzer -s none -a
# Logs go to $LOGS (default /tmp/tacdiff-fuzz-logs); the minimised corpora to $LOGS/min-<target>,
# to be copied over tests/fuzz/corpus/<target> once reviewed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
s=${1:-600}; shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(task_yaml tree_yaml object_yaml rhai_script model_safetensors onnx_model dataset)
bin=${CARGO_TARGET_DIR:-tests/fuzz/libfuzzer/target}/x86_64-unknown-linux-gnu/release
logs=${LOGS:-/tmp/tacdiff-fuzz-logs}
mkdir -p "$logs/bin"
for t in "${targets[@]}"; do
  cp "$bin/$t" "$logs/bin/$t"   # a copy, so that rebuilding during a run is safe
  mkdir -p "tests/fuzz/libfuzzer/artifacts/$t"
  echo "$(date +%T) start $t" | tee -a "$logs/fuzz-all.log"
  /usr/bin/time -v "$logs/bin/$t" "tests/fuzz/corpus/$t" -max_total_time="$s" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="tests/fuzz/libfuzzer/artifacts/$t/" \
    > "$logs/fuzz-$t.log" 2>&1 || echo "rc=$?" >> "$logs/fuzz-$t.log"
  rm -rf "$logs/junk-$t" "$logs/min-$t"; mkdir -p "$logs/junk-$t"
  # Edge coverage only (-use_counters=0), then a greedy set cover capped at 300 files.
  "$logs/bin/$t" -merge=1 -use_counters=0 -merge_control_file="$logs/ctl-$t" "$logs/junk-$t" \
    "tests/fuzz/corpus/$t" > "$logs/merge-$t.log" 2>&1
  python3 tests/fuzz/scripts/min-corpus.py "$logs/ctl-$t" "$logs/min-$t" 300 | tee -a "$logs/fuzz-all.log"
done
