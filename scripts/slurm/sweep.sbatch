#!/bin/bash
# A sweep as a Slurm job array: the points whose index ≡ K mod N per array task, all writing
# into one output folder on a shared file system, then a merge job that runs once every shard
# has succeeded (--dependency=afterok).
#
# Usage, on the login node (it submits itself):
#   SHARDS=4 bash scripts/slurm/sweep.sbatch configs/sweeps/gates.toml sweeps/gates [--backend flex]
# Environment: MTLRP (the binary; default mtlrp on PATH), SHARDS (default 4). A shard that
# fails or is killed is resubmitted as it was (finished points are skipped, others resume):
#   SHARDS=4 sbatch --array=K scripts/slurm/sweep.sbatch SWEEP.toml OUT [the same flags]
# then `mtlrp sweep --merge OUT`.
#
# Resources of one shard (edit to fit your cluster; command-line options of sbatch override):
#SBATCH --job-name=mtlrp-sweep
#SBATCH --cpus-per-task=2
#SBATCH --mem=6G
#SBATCH --time=04:00:00
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
MTLRP=${MTLRP:-mtlrp}
SWEEP=${1:?usage: bash sweep.sbatch SWEEP.toml OUT [sweep flags]}
OUT=${2:?usage: bash sweep.sbatch SWEEP.toml OUT [sweep flags]}
shift 2

if [[ -z ${SLURM_ARRAY_TASK_ID:-} ]]; then
    export SHARDS=${SHARDS:-4}
    array=$(sbatch --parsable --array="0-$((SHARDS - 1))" "$0" "$SWEEP" "$OUT" "$@")
    merge=$(sbatch --parsable --job-name=mtlrp-sweep-merge --cpus-per-task=1 --mem=2G --time=00:30:00 \
        --output="slurm-%x-%j.out" --dependency="afterok:${array%%;*}" --kill-on-invalid-dep=yes \
        --wrap="$(printf '%q ' "$MTLRP" sweep --merge "$OUT")")
    echo "submitted ${SHARDS} shards as job ${array%%;*} and their merge as job ${merge%%;*}"
    exit 0
fi

exec "$MTLRP" sweep --config "$SWEEP" --out "$OUT" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS:?set SHARDS to the number of shards of the run}" "$@"
