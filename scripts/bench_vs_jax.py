#!/usr/bin/env python3
"""`mtlrp bench train` beside the JAX reference, in alternating rounds.

A noisy machine (a VM whose speed drifts between minutes) makes absolute times and ratios of
runs far apart meaningless, so every round runs all of them back to back and the ratios are
taken within a round:

    python3 scripts/bench_vs_jax.py --mtlrp target/release/mtlrp --backend flex --rounds 4
    python3 scripts/bench_vs_jax.py --mtlrp NEW --base OLD --backend flex   # two builds

Per round: the JAX reference's one-model jit (1 thread) and its vmap of 8 models (2 threads),
then each binary's `bench train --population 8` (own batches) and `--population 4 --shared`.
Needs jax, optax and numpy in the python running it (bench/reference/README.md).
"""

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

JAX = Path(__file__).resolve().parent.parent / "bench" / "reference" / "jax_mtlrp.py"


def last_json(args):
    """The JSON a command prints: its whole output (mtlrp), or its last line (the JAX script)."""
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    try:
        return json.loads(out)
    except json.JSONDecodeError:
        return json.loads(out.strip().splitlines()[-1])


def jax_epoch(mode_args):
    return last_json([sys.executable, str(JAX), *mode_args])["sec_per_epoch_median"]


def mtlrp(binary, backend, extra):
    return last_json([binary, "bench", "train", "--backend", backend, *extra])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mtlrp", required=True, help="the mtlrp binary to time")
    p.add_argument("--base", help="a second mtlrp binary (e.g. the commit before), timed in the same rounds")
    p.add_argument("--backend", default="flex")
    p.add_argument("--rounds", type=int, default=4)
    a = p.parse_args()
    binaries = {"mtlrp": a.mtlrp} | ({"base": a.base} if a.base else {})
    rows = []
    for r in range(a.rounds):
        row = {
            "jax jit, s/epoch": jax_epoch(["run", "--threads", "1", "--batch", "100", "--epochs", "21", "--mode", "step"]),
            "jax vmap 8, s/epoch per model": jax_epoch(["population", "--models", "8", "--threads", "2", "--epochs", "6"])
            / 8,
        }
        for name, binary in binaries.items():
            pop = mtlrp(binary, a.backend, ["--population", "8", "--epochs", "6"])
            shared = mtlrp(binary, a.backend, ["--population", "4", "--shared", "--epochs", "11"])
            row[f"{name} R=8, s/epoch per member"] = pop["per_member_seconds_per_epoch"]
            row[f"{name} R=8 per member / jax vmap"] = pop["per_member_seconds_per_epoch"] / row["jax vmap 8, s/epoch per model"]
            row[f"{name} 4 shared / one encoder"] = shared["population_over_single"]
            row[f"{name} 4 shared, s/epoch"] = shared["population_seconds_per_epoch"]
        rows.append(row)
        print(f"round {r + 1}: " + ", ".join(f"{k} {v:.4g}" for k, v in row.items()), file=sys.stderr)
    if a.base:
        for key in ["R=8, s/epoch per member", "4 shared, s/epoch"]:
            for row in rows:
                row[f"mtlrp / base, {key}"] = row[f"mtlrp {key}"] / row[f"base {key}"]
    print(f"| {a.backend}, {a.rounds} rounds | median | range |\n| --- | --- | --- |")
    for key in rows[0]:
        values = [row[key] for row in rows]
        print(f"| {key} | {statistics.median(values):.4g} | {min(values):.4g}–{max(values):.4g} |")


if __name__ == "__main__":
    main()
