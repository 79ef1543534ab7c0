#!/usr/bin/env bash
# The paper's evaluation as a Slurm job array: array task I runs shard I/N of the grid.
# Submit from the repository root (tacdiff on PATH, e.g. target/release):
#   sbatch --array=0-7 doc/examples/experiment-slurm.sh
# then, when every task has finished, join the shards:
#   sbatch --dependency=afterok:<array job id> --wrap \
#     'tacdiff experiment merge out/paper/shard-* --out out/paper/merged'
# A task that was killed (preempted, timed out) continues where it stopped when resubmitted:
#   sbatch --array=3 doc/examples/experiment-slurm.sh
#SBATCH --job-name=tacdiff-paper
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=out/slurm-%A_%a.log
set -euo pipefail
CONFIG=${CONFIG:-trees/experiments/paper.yaml}
OUT=${OUT:-out/paper}
# The number of shards: the array's size (--array=0-7 gives 8).
SHARDS=${SLURM_ARRAY_TASK_COUNT:-8}
tacdiff experiment "$CONFIG" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --jobs "${SLURM_CPUS_PER_TASK:-1}"
