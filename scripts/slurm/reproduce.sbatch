#!/bin/bash
# The paper's reproduction as a Slurm job array: one shard of the jobs (method × repetition of
# every figure) per array task, all writing into one output folder on a shared file system,
# then a merge job that runs once every shard has succeeded (--dependency=afterok).
#
# Usage, on the login node (it submits itself):
#   SHARDS=4 bash scripts/slurm/reproduce.sbatch artifacts/reproduce [--quick] [--backend flex] \
#       [--overlay configs/overlays/paper-settings.toml] [--set experiment.seed=3]
# Every flag after OUT goes to each shard as it is; the merge reads them from reproduce.json.
# Environment: MTLRP (the binary; default mtlrp on PATH), SHARDS (default 4). A shard that
# fails or is killed is resubmitted as it was and resumes:
#   SHARDS=4 sbatch --array=K scripts/slurm/reproduce.sbatch OUT [the same flags]
# then `mtlrp reproduce --merge OUT`; a merge of an incomplete folder names the missing jobs.
#
# Resources of one shard (edit to fit your cluster; command-line options of sbatch override):
#SBATCH --job-name=mtlrp-reproduce
#SBATCH --cpus-per-task=2
#SBATCH --mem=6G
#SBATCH --time=04:00:00
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
MTLRP=${MTLRP:-mtlrp}
OUT=${1:?usage: bash reproduce.sbatch OUT [reproduce flags]}
shift

if [[ -z ${SLURM_ARRAY_TASK_ID:-} ]]; then
    export SHARDS=${SHARDS:-4}
    array=$(sbatch --parsable --array="0-$((SHARDS - 1))" "$0" "$OUT" "$@")
    merge=$(sbatch --parsable --job-name=mtlrp-merge --cpus-per-task=1 --mem=2G --time=00:30:00 \
        --output="slurm-%x-%j.out" --dependency="afterok:${array%%;*}" --kill-on-invalid-dep=yes \
        --wrap="$(printf '%q ' "$MTLRP" reproduce --merge "$OUT")")
    echo "submitted ${SHARDS} shards as job ${array%%;*} and their merge as job ${merge%%;*}"
    exit 0
fi

exec "$MTLRP" reproduce --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS:?set SHARDS to the number of shards of the run}" "$@"
