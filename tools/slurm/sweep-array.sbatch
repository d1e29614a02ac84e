#!/bin/bash
# The README's sharded sweep as a Slurm array job: task K of N runs shard K/N of SPEC into
# OUT/shardK (--resume: a requeued task continues where it stopped). Submit from the repository
# root; merge afterwards (tools/slurm/ci-test.sh does both):
#
#   sbatch --array=1-8 --cpus-per-task=8 tools/slurm/sweep-array.sbatch sweeps/my_sweep.json results/my_sweep
#   sbatch --dependency=afterok:<jobid> --wrap "graspmap merge results/my_sweep/shard* --out results/my_sweep/merged"
#
# GRASPMAP (default: target/release/graspmap) is the binary to run.
#SBATCH --job-name=graspmap-sweep
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
spec=${1:?usage: sweep-array.sbatch SPEC OUT}
out=${2:?usage: sweep-array.sbatch SPEC OUT}
bin=${GRASPMAP:-target/release/graspmap}
k=${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array=1-N)}
n=${SLURM_ARRAY_TASK_COUNT:?run as an array job}
"$bin" sweep "$spec" --shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$out/shard$k" --resume
