#!/usr/bin/env bash
# Copies what a later `mtlrp reproduce --out DEST` resumes from and `--merge` gathers out of a
# reproduce folder SRC, small enough to keep in git: the claims (reproduce.json, shard records,
# every figure's experiment.json), the state.json of every FINISHED job (its rows: a finished job
# is skipped on resume and needs nothing else), and the whole folders of the four jobs whose final
# encoders Fig. 4 and Fig. 6 draw (repetition 0 of fig3-static's mtlrp and lrp-4 and of
# fig3-dynamic's mtlrp and lrp-2). Unfinished jobs are left out: they rerun from their start.
#
#   scripts/keep-run.sh artifacts/full docs/results/run-record
#   mkdir -p artifacts/full && cp -r docs/results/run-record/. artifacts/full/
#   mtlrp reproduce --backend flex --out artifacts/full     # the backend the run claimed
set -euo pipefail
if (($# != 2)); then
    echo "usage: $0 SRC DEST (SRC: a reproduce folder)" >&2
    exit 2
fi
src=${1%/} dest=${2%/}
[[ -f $src/reproduce.json ]] || { echo "$src holds no reproduction (no reproduce.json)" >&2; exit 2; }
if [[ -f $dest/reproduce.json ]] && ! cmp -s "$src/reproduce.json" "$dest/reproduce.json"; then
    echo "$dest holds a record of a reproduction at another scale; choose another DEST" >&2
    exit 2
fi
mkdir -p "$dest"
cp "$src/reproduce.json" "$dest/"
[[ -d $src/shards ]] && cp -r "$src/shards" "$dest/"
# A job's top-level "finished" (state.json is written pretty, two spaces deep), not a row's.
finished() { grep -q '^  "finished": true,$' "$1"; }
kept=0
for claim in "$src"/*/experiment.json; do
    [[ -f $claim ]] || continue
    figure=$(basename "$(dirname "$claim")")
    mkdir -p "$dest/$figure"
    cp "$claim" "$dest/$figure/"
    for state in "$src/$figure"/jobs/*/rep*/state.json; do
        [[ -f $state ]] || continue
        finished "$state" || continue
        job=${state#"$src/"}
        job=${job%/state.json}
        mkdir -p "$dest/$job"
        cp "$state" "$dest/$job/"
        kept=$((kept + 1))
    done
done
for job in fig3-static/jobs/{mtlrp,lrp-4}/rep00 fig3-dynamic/jobs/{mtlrp,lrp-2}/rep00; do
    if [[ -f $src/$job/state.json ]] && finished "$src/$job/state.json"; then
        rm -rf "${dest:?}/$job"
        mkdir -p "$dest/$job"
        cp -r "$src/$job"/{state.json,data-r*.npz,agent-r*} "$dest/$job/"
    fi
done
echo "kept $kept finished jobs of $src in $dest ($(du -sh "$dest" | cut -f1))"
