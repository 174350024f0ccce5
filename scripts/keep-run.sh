#!/usr/bin/env bash
# Copies what a later `mtlrp reproduce --out DEST` resumes from and `--merge` gathers out of a
# reproduce folder SRC, small enough to keep in git: the claims (reproduce.json, shard records,
# every figure's experiment.json), the state.json of every FINISHED job (its rows: a finished job
# is skipped on resume and needs nothing else), and the whole folders of the two jobs whose final
# encoders Fig. 4 and Fig. 6 draw (fig3-static's mtlrp and lrp-4 repetition 0). Unfinished jobs
# are left out: they rerun from their start.
#
#   scripts/keep-run.sh artifacts/reproduce docs/results/run-record
#   cp -r docs/results/run-record artifacts/reproduce && mtlrp reproduce --out artifacts/reproduce
set -euo pipefail
if (($# != 2)); then
    echo "usage: $0 SRC DEST (SRC: a reproduce folder)" >&2
    exit 2
fi
src=${1%/} dest=${2%/}
[[ -f $src/reproduce.json ]] || { echo "$src holds no reproduction (no reproduce.json)" >&2; exit 2; }
mkdir -p "$dest"
cp "$src/reproduce.json" "$dest/"
[[ -d $src/shards ]] && cp -r "$src/shards" "$dest/"
kept=0
for claim in "$src"/*/experiment.json; do
    figure=$(basename "$(dirname "$claim")")
    mkdir -p "$dest/$figure"
    cp "$claim" "$dest/$figure/"
    for state in "$src/$figure"/jobs/*/rep*/state.json; do
        [[ -f $state ]] || continue
        grep -q '"finished": true' "$state" || continue
        job=${state#"$src/"}
        job=${job%/state.json}
        mkdir -p "$dest/$job"
        cp "$state" "$dest/$job/"
        kept=$((kept + 1))
    done
done
for method in mtlrp lrp-4; do
    job=fig3-static/jobs/$method/rep00
    if [[ -f $src/$job/state.json ]] && grep -q '"finished": true' "$src/$job/state.json"; then
        rm -rf "${dest:?}/$job"
        mkdir -p "$dest/$job"
        cp -r "$src/$job"/{state.json,data-r*.npz,agent-r*} "$dest/$job/"
    fi
done
echo "kept $kept finished jobs of $src in $dest ($(du -sh "$dest" | cut -f1))"
