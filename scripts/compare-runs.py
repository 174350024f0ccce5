#!/usr/bin/env python3
"""Two finished `mtlrp reproduce` folders side by side: the tables of docs/results/paper-settings.md
and docs/results/seed-3.md.

    python3 scripts/compare-runs.py A B --labels "seed 1" "seed 3" > tables.md
    python3 scripts/compare-runs.py DEFAULTS PAPER --paired --labels defaults "paper's settings"

Each folder needs report.md and every figure's results.csv (a run, or `mtlrp reproduce --merge` of
a kept record such as docs/results/run-record); with --partial, the figures one of them has not
finished (`mtlrp reproduce --merge DIR --partial`) are left out. Prints four tables:

1. the claims of both reports, side by side;
2. per figure and encoder method, how many repetitions' final encoders track every task (every
   task's controlled car at an affine R² >= 0.8 from the states) and the worst task R² of any;
3. per figure and encoder method, the tracking failures over all stages: (stage, repetition)
   pairs whose encoder misses R² 0.8 on some task;
4. every method's final reward (the low-noise one of `rl.final_test_episodes_per_task`) with
   B - A and its 90 % interval.

--paired: the runs share their repetitions' seeds (the same experiment seed, another setting), so
tables 2 to 4 compare the repetitions both ran, and B - A is the mean of per-repetition
differences. Without it (other experiment seeds) the repetitions are independent samples: B - A
is the difference of the means, with Welch's interval."""
import argparse
import csv
import functools
import re
import statistics as st
from pathlib import Path

FIGS = ["fig3-static", "fig3-dynamic", "fig5-three-cars", "fig7-task-coherence"]
TRACKING = 0.8
# Student's t, two-sided 90 % (the 0.95 quantile), by degrees of freedom; beyond 30, 30's.
T90 = [6.314, 2.920, 2.353, 2.132, 2.015, 1.943, 1.895, 1.860, 1.833, 1.812, 1.796, 1.782, 1.771,
       1.761, 1.753, 1.746, 1.740, 1.734, 1.729, 1.725, 1.721, 1.717, 1.714, 1.711, 1.708, 1.706,
       1.703, 1.701, 1.699, 1.697]


def t90(df):
    """The quantile at the degrees of freedom rounded down: never narrower than the exact one."""
    return T90[min(max(int(df), 1), len(T90)) - 1]


def claims(report):
    rows, on = [], False
    for line in report.read_text().splitlines():
        if line.startswith("| claim (paper)"):
            on = True
        elif on and line.startswith("| ---"):
            continue
        elif on and line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            rows.append((cells[0], cells[-1].replace("**", "")))
        elif on:
            break
    if not rows:
        raise SystemExit(f"{report}: no claims table (a line starting '| claim (paper)')")
    return rows


def claim_key(claim):
    """A claim without the stages its data chose ("(d = 8000; the paper: 8 000)"), which differ
    between runs of one claim."""
    return re.sub(r"\s*\([^()]*d = [^()]*\)", "", claim)


@functools.cache  # each figure's rows are read once, whichever table asks first
def results(folder, fig):
    path = folder / fig / "results.csv"
    if not path.is_file():
        raise SystemExit(f"{path}: missing (is {folder} a finished reproduce folder?)")
    return list(csv.DictReader(open(path)))


def finished_in_both(a, b, partial):
    """The figures both runs have finished; with `partial`, those that one of them has not are
    left out (with a line that says so) instead of refused."""
    figs = []
    for fig in FIGS:
        ends = [last_round(results(run, fig)) if (run / fig / "results.csv").is_file() else 0 for run in (a, b)]
        if ends[0] == ends[1] > 0:
            figs.append(fig)
        elif partial:
            print(f"Left out: {fig} (its last stage: round {ends[0]} in {a}, {ends[1]} in {b}).\n")
        else:
            raise SystemExit(f"{fig} has not run to the same last round in both ({ends}); --partial leaves it out")
    return figs


def last_round(rows):
    return max((int(r["round"]) for r in rows), default=0)


def final_rewards(rows):
    """method -> {repetition: final reward} at the last round."""
    last, out = last_round(rows), {}
    for r in rows:
        if int(r["round"]) == last:
            out.setdefault(r["method"], {})[int(r["repetition"])] = float(r["final_reward"] or r["reward"])
    return out


def tracking(rows):
    """Encoder method -> {repetition: [min task R² per stage, in round order]}."""
    out = {}
    for r in sorted(rows, key=lambda r: int(r["round"])):
        if r["min_position_r2"]:
            out.setdefault(r["method"], {}).setdefault(int(r["repetition"]), []).append(float(r["min_position_r2"]))
    return out


def only(by_rep, reps):
    return {k: v for k, v in by_rep.items() if k in reps}


def final_cell(by_rep):
    if not by_rep:
        return "–"
    finals = [stages[-1] for stages in by_rep.values()]
    return f"{sum(x >= TRACKING for x in finals)} of {len(finals)} ({min(finals):.3f})"


def stages_cell(by_rep):
    if not by_rep:
        return "–"
    every = [x for stages in by_rep.values() for x in stages]
    failing = sum(any(x < TRACKING for x in stages) for stages in by_rep.values())
    return f"{sum(x < TRACKING for x in every)} of {len(every)} (in {failing} of {len(by_rep)} repetitions)"


def difference(a, b, paired, labels):
    """B - A as 'mean ± s.e., [lo, hi]' with a 90 % t interval, and how often B is higher."""
    if paired:
        reps = sorted(set(a) & set(b))
        diffs = [b[r] - a[r] for r in reps]
        if len(diffs) < 2:
            return "–"
        mean, se, df = st.mean(diffs), st.stdev(diffs) / len(diffs) ** 0.5, len(diffs) - 1
        higher = f"higher in {sum(d > 0 for d in diffs)} of {len(diffs)}"
    else:
        xa, xb = list(a.values()), list(b.values())
        if len(xa) < 2 or len(xb) < 2:
            return "–"
        va, vb = st.variance(xa) / len(xa), st.variance(xb) / len(xb)
        mean, se = st.mean(xb) - st.mean(xa), (va + vb) ** 0.5
        # Welch–Satterthwaite; two constant samples leave no spread to estimate.
        df = (va + vb) ** 2 / (va**2 / (len(xa) - 1) + vb**2 / (len(xb) - 1)) if va + vb > 0 else 1
        higher = f"{labels[1]} above {labels[0]}'s mean in {sum(x > st.mean(xa) for x in xb)} of {len(xb)}"
    half = t90(df) * se
    return f"{mean:+.2f} ± {se:.2f}, [{mean - half:+.2f}, {mean + half:+.2f}] ({higher})"


def mean_se(by_rep):
    xs = list(by_rep.values())
    se = st.stdev(xs) / len(xs) ** 0.5 if len(xs) > 1 else float("nan")
    return f"{st.mean(xs):.2f} ± {se:.2f} ({len(xs)})"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", type=Path)
    p.add_argument("b", type=Path)
    p.add_argument("--labels", nargs=2, default=["A", "B"], metavar=("A", "B"))
    p.add_argument("--paired", action="store_true", help="the runs share their repetitions' seeds")
    p.add_argument("--partial", action="store_true", help="leave out the figures one run has not finished")
    args = p.parse_args()
    la, lb = args.labels

    ca, cb = claims(args.a / "report.md"), claims(args.b / "report.md")
    by_key = {claim_key(c): v for c, v in cb}
    mark = lambda v: f"**{v}**" if v in ("partly", "no") else v
    print(f"| claim (paper) | {la} | {lb} |\n| --- | --- | --- |")
    for claim, va in ca:
        print(f"| {claim} | {mark(va)} | {mark(by_key.get(claim_key(claim), 'not in its report'))} |")
    in_a = {claim_key(c) for c, _ in ca}
    for claim, vb in cb:
        if claim_key(claim) not in in_a:
            print(f"| {claim} | not in its report | {mark(vb)} |")
    count = lambda verdicts, v: sum(x == v for x in verdicts)
    for label, verdicts in ((la, [v for _, v in ca]), (lb, [v for _, v in cb])):
        other = len(verdicts) - sum(count(verdicts, v) for v in ("holds", "partly", "no"))
        rest = f", {other} not judged or not final" if other else ""
        print(f"\n{label}: {count(verdicts, 'holds')} hold, {count(verdicts, 'partly')} partly, {count(verdicts, 'no')} no{rest}.", end="")
    print("\n")

    figs = finished_in_both(args.a, args.b, args.partial)
    ta = {fig: tracking(results(args.a, fig)) for fig in figs}
    tb = {fig: tracking(results(args.b, fig)) for fig in figs}
    shared = lambda fig, m: set(ta[fig].get(m, {})) & set(tb[fig].get(m, {}))
    a_only = lambda fig, m: only(ta[fig][m], shared(fig, m)) if args.paired else ta[fig][m]
    for title, cell in (("final encoders tracking every task (worst task R²)", final_cell),
                        ("stages whose encoder misses a task", stages_cell)):
        extra = f" | {la}, the repetitions {lb} ran" if args.paired else ""
        print(f"| figure | encoder | {la}: {title}{extra} | {lb} |")
        print("| --- " * (5 if args.paired else 4) + "|")
        for fig in figs:
            for m in ta[fig]:
                both = f" | {cell(a_only(fig, m))}" if args.paired else ""
                print(f"| {fig} | {m} | {cell(ta[fig][m])}{both} | {cell(tb[fig].get(m, {}))} |")
        print()

    kind = "paired: mean ± s.e." if args.paired else "difference of means ± s.e. (Welch)"
    print(f"| figure | method | {la}: mean ± s.e. (repetitions) | {lb} | {lb} − {la}, {kind}, 90 % interval |")
    print("| --- | --- | --- | --- | --- |")
    for fig in figs:
        fa, fb = final_rewards(results(args.a, fig)), final_rewards(results(args.b, fig))
        for m in fa:
            a = only(fa[m], set(fb.get(m, {}))) if args.paired else fa[m]
            b = fb.get(m, {})
            if not b:
                continue
            print(f"| {fig} | {m} | {mean_se(a)} | {mean_se(b)} | {difference(a, b, args.paired, args.labels)} |")


if __name__ == "__main__":
    main()
