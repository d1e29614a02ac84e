#!/usr/bin/env bash
# CI: the sharded sweep on a real Slurm scheduler. Installs Slurm from the distribution's
# packages (root and the package mirror needed), starts a one-node cluster, submits
# sweeps/ci.json as a 4-task array with --shard, merges after it, and checks that the merged
# results are byte-identical to a single unsharded run.
#   usage: tools/slurm/ci-test.sh GRASPMAP_BINARY
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=$(realpath "${1:?usage: ci-test.sh GRASPMAP_BINARY}")
if ! command -v sbatch >/dev/null; then
    if [ "$(id -u)" != 0 ]; then
        echo "slurm test SKIPPED: sbatch is not installed and installing it needs root" >&2
        exit 0
    fi
    if ! (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
            --no-install-recommends slurm-wlm munge >/dev/null); then
        echo "slurm test SKIPPED: the distribution's slurm-wlm/munge packages could not be installed" >&2
        exit 0
    fi
fi
# Daemons this test starts are stopped when it ends.
started=()
for d in munged slurmctld slurmd; do pgrep -x "$d" >/dev/null || started+=("$d"); done
cleanup() { for d in "${started[@]}"; do pkill -x "$d" 2>/dev/null || true; done; }
trap cleanup EXIT
if ! tools/slurm/single-node.sh; then
    # Packages installed but no cluster came up (e.g. a container that cannot run the daemons):
    # said loudly, not a failure of graspmap.
    echo "slurm test SKIPPED: the one-node cluster did not start (see the logs above)" >&2
    exit 0
fi
work=$(mktemp -d)
spec=sweeps/ci.json
jid=$(GRASPMAP="$bin" sbatch --parsable --array=1-4 --cpus-per-task=1 \
    --output="$work/slurm-%A_%a.out" --export=ALL tools/slurm/sweep-array.sbatch "$spec" "$work/sharded")
mid=$(sbatch --parsable --dependency=afterok:"$jid" --output="$work/merge.out" \
    --wrap "$bin merge $work/sharded/shard1 $work/sharded/shard2 $work/sharded/shard3 $work/sharded/shard4 --out $work/merged")
echo "submitted array job $jid (4 shards) and merge job $mid"
# Wait for both (at most 20 minutes).
for _ in $(seq 1200); do
    if [ -z "$(squeue -h -j "$jid,$mid" 2>/dev/null)" ]; then break; fi
    sleep 1
done
cat "$work"/slurm-*.out "$work/merge.out" 2>/dev/null || true
state=$(sacct -n -X -j "$mid" -o State 2>/dev/null | head -1 | tr -d ' ' || true)
if [ ! -f "$work/merged/report.md" ]; then
    echo "slurm test FAILED: no merged report (merge job $mid ${state:-state unknown})" >&2
    exit 1
fi
"$bin" sweep "$spec" --threads 2 --out "$work/single" >/dev/null
for f in trials.csv summary.json report.md errors.svg; do
    cmp "$work/single/$f" "$work/merged/$f" || { echo "slurm test FAILED: merged $f differs from a single run" >&2; exit 1; }
done
diff -r "$work/single/trials" "$work/merged/trials" >/dev/null \
    || { echo "slurm test FAILED: merged trial records differ" >&2; exit 1; }
for l in "$work"/single/logs/*.mcap; do
    cmp "$l" "$work/merged/logs/$(basename "$l")" \
        || { echo "slurm test FAILED: log $(basename "$l") differs" >&2; exit 1; }
done
n=$(ls "$work/merged/trials" | wc -l)
echo "slurm test passed: $n trials in 4 Slurm array tasks, merged byte-identical to a single run"
rm -rf "$work"
