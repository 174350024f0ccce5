#!/usr/bin/env python3
"""The tables of docs/results/paper-settings.md from two reproduce folders (run records):

    python3 scripts/paper-settings-tables.py DEFAULTS PAPER > tables.md

DEFAULTS is the full run under the defaults (10 repetitions: `mtlrp reproduce --merge` of a copy
of docs/results/run-record gives it), PAPER the run under
configs/overlays/paper-settings.toml (repetitions 0-4 of the same experiment seed): each needs
report.md and every figure's results.csv. Prints the claims side by side, the final encoders
tracking every task (R² >= 0.8) and the paired final rewards of the encoder methods."""
import csv, re, sys
from pathlib import Path

full, paper = Path(sys.argv[1]), Path(sys.argv[2])
FIGS = ["fig3-static", "fig3-dynamic", "fig5-three-cars", "fig7-task-coherence"]

def claims(report):
    rows, on = [], False
    for line in report.read_text().splitlines():
        if line.startswith("| claim (paper)"):
            on = True
            continue
        if on and line.startswith("| ---"):
            continue
        if on and line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            rows.append((cells[0], cells[1], cells[-1].replace("**", "")))
        elif on:
            break
    return rows

def finals(results, reps):
    """Per encoder method: list of (rep, min_position_r2, final_reward) at the last round."""
    rows = list(csv.DictReader(open(results)))
    last = max(int(r["round"]) for r in rows)
    out = {}
    for r in rows:
        if int(r["round"]) != last or not r["min_position_r2"] or int(r["repetition"]) not in reps:
            continue
        out.setdefault(r["method"], []).append((int(r["repetition"]), float(r["min_position_r2"]), float(r["final_reward"] or r["reward"])))
    return out

a, b = claims(full / "report.md"), claims(paper / "report.md")
assert [x[0].split(" (")[0] for x in a] == [x[0].split(" (")[0] for x in b], "the two reports list other claims"
print("| claim (paper) | defaults: seed 1, 10 repetitions | paper's settings: seed 1, repetitions 0–4 |")
print("| --- | --- | --- |")
for (claim, _, va), (_, mb, vb) in zip(a, b):
    mark = lambda v: v if v in ("holds", "not judged at this scale") else f"**{v}**"
    print(f"| {claim} | {mark(va)} | {mark(vb)} |")
print()
print("| figure | encoder | defaults, all 10: tracking every task (worst R²) | defaults, repetitions 0–4 | paper's settings, repetitions 0–4 |")
print("| --- | --- | --- | --- | --- |")
for fig in FIGS:
    d10, d5, p5 = (finals(full / fig / "results.csv", range(10)), finals(full / fig / "results.csv", range(5)),
                   finals(paper / fig / "results.csv", range(5)))
    for method in d10:
        cell = lambda rows: f"{sum(r2 >= 0.8 for _, r2, _ in rows)} of {len(rows)} ({min(r2 for _, r2, _ in rows):.3f})" if rows else "–"
        print(f"| {fig} | {method} | {cell(d10[method])} | {cell(d5.get(method, []))} | {cell(p5.get(method, []))} |")
print()
print("| figure | method | defaults, repetitions 0–4 | paper's settings, repetitions 0–4 | paper − defaults, paired: mean ± s.e., 90 % interval (higher in) |")
print("| --- | --- | --- | --- | --- |")
import statistics as st
for fig in FIGS:
    def all_final(path):
        rows = list(csv.DictReader(open(path)))
        last = max(int(r["round"]) for r in rows)
        out = {}
        for r in rows:
            if int(r["round"]) == last and int(r["repetition"]) < 5:
                out.setdefault(r["method"], {})[int(r["repetition"])] = float(r["final_reward"] or r["reward"])
        return out
    d, p = all_final(full / fig / "results.csv"), all_final(paper / fig / "results.csv")
    for method in d:
        reps = sorted(set(d[method]) & set(p.get(method, {})))
        if not reps or not method.startswith(("mtlrp", "lrp")):
            continue
        diffs = [p[method][r] - d[method][r] for r in reps]
        se = st.stdev(diffs) / len(diffs) ** 0.5 if len(diffs) > 1 else float("nan")
        mean = lambda xs: sum(xs) / len(xs)
        t = {2: 6.314, 3: 2.920, 4: 2.353, 5: 2.132, 6: 2.015, 7: 1.943, 8: 1.895, 9: 1.860, 10: 1.833}[len(diffs)]
        lo, hi = mean(diffs) - t * se, mean(diffs) + t * se
        print(f"| {fig} | {method} | {mean([d[method][r] for r in reps]):.2f} | {mean([p[method][r] for r in reps]):.2f} | "
              f"{mean(diffs):+.2f} ± {se:.2f}, [{lo:+.2f}, {hi:+.2f}] ({sum(x > 0 for x in diffs)} of {len(diffs)}) |")
