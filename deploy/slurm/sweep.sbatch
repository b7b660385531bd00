#!/usr/bin/env bash
# An eddy sweep on a Slurm cluster: an array job of SHARDS tasks, each flying one contiguous
# shard of the run list with `eddy sweep run` on the task's CPUs (the shard comes from
# SLURM_ARRAY_TASK_ID), then a merge job that starts when they have all ended and writes the
# sweep's summary into OUT.
#
#   deploy/slurm/sweep.sbatch SWEEP.toml OUT [SHARDS]     # submits both; prints their job ids
#
# Run it with bash (not sbatch): it submits itself. OUT must be on a file system all nodes
# share; shard I writes OUT/shard-I, the merge OUT/summary.*. Submitting again resumes: each
# task flies only the runs its shard still misses. Settings, from the environment:
#   EDDY     the eddy binary (default: `eddy` on PATH)
#   CPUS     CPUs per array task, = runs flown at once (default 2)
#   and sbatch's own SBATCH_* variables (SBATCH_PARTITION, SBATCH_TIMELIMIT, SBATCH_ACCOUNT…).
#SBATCH --job-name=eddy-sweep
#SBATCH --cpus-per-task=2
set -euo pipefail

EDDY=${EDDY:-eddy}
mode=${1:?usage: sweep.sbatch SWEEP.toml OUT [SHARDS]}

case "$mode" in
  shard)  # one array task
    sweep=$2 out=$3
    exec "$EDDY" sweep run "$sweep" --out "$out/shard-$SLURM_ARRAY_TASK_ID" --quiet
    ;;
  merge)  # after the array job
    out=$3 shards=$4
    dirs=()
    for i in $(seq 1 "$shards"); do
      [[ -f $out/shard-$i/runs.jsonl ]] && dirs+=("$out/shard-$i")
    done
    (( ${#dirs[@]} > 0 )) || { echo "sweep.sbatch: no shard of $out has any output" >&2; exit 1; }
    exec "$EDDY" sweep merge "${dirs[@]}" --out "$out"
    ;;
esac

# Not inside a job: submit the array and the merge.
sweep=$(realpath "$1")
out=$(realpath -m "${2:?usage: sweep.sbatch SWEEP.toml OUT [SHARDS]}")
shards=${3:-4}
cpus=${CPUS:-2}
"$EDDY" sweep list "$sweep" > /dev/null   # a bad sweep file fails here, before anything is queued
mkdir -p "$out"
script=$(realpath "${BASH_SOURCE[0]}")
array=$(sbatch --parsable --array="1-$shards" --cpus-per-task="$cpus" --output="$out/slurm-%A_%a.out" \
  --export=ALL,EDDY="$EDDY" "$script" shard "$sweep" "$out")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterany:$array" --cpus-per-task=1 --job-name=eddy-sweep-merge \
  --output="$out/slurm-%j-merge.out" --export=ALL,EDDY="$EDDY" "$script" merge "$sweep" "$out" "$shards")
merge=${merge%%;*}
echo "array $array merge $merge"
