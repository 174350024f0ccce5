"""The supervised ceiling of a linear encoder: the held-out R² of the controlled car's position
from the best linear map of the pixels (ridge regression), per task.

    python3 scripts/linear_ceiling.py DIR/jobs/mtlrp/rep00 [...]

Each argument is a job folder of `mtlrp experiment`; its `data-r*.npz` are concatenated. Per
task, the map is fitted on the odd episodes and scored on the even ones; the best of five ridge
strengths is printed. An MT-LRP state of a task is a linear map of the pixels, so its affine R²
of the position cannot beat this figure (up to the ridge's regularisation).
"""
import glob
import re
import sys

import numpy as np

KEYS = ["observations", "positions", "tasks", "episode_starts"]


def load(job):
    files = glob.glob(f"{job}/data-r*.npz")
    if not files:
        sys.exit(f"{job}: no data-r*.npz (expected a job folder of `mtlrp experiment`)")
    files.sort(key=lambda f: int(re.search(r"data-r(\d+)\.npz$", f).group(1)))
    parts = [np.load(f) for f in files]
    return {k: np.concatenate([p[k] for p in parts]) for k in KEYS}


def r2(y, pred):
    return 1 - ((y - pred) ** 2).sum() / ((y - y.mean(0)) ** 2).sum()


def ceiling(x, y, test):
    mu, y_mu = x[~test].mean(0), y[~test].mean(0)
    a = x[~test] - mu
    best = -np.inf
    for lam in [1e-3, 1e-2, 1e-1, 1.0, 10.0]:
        b = np.linalg.solve(a.T @ a + lam * np.eye(a.shape[1]), a.T @ (y[~test] - y_mu))
        best = max(best, r2(y[test], (x[test] - mu) @ b + y_mu))
    return best


for job in sys.argv[1:]:
    d = load(job)
    scores = []
    for task in np.unique(d["tasks"]):
        m = d["tasks"] == task
        episode = np.cumsum(d["episode_starts"][m])
        x, y = d["observations"][m].astype(np.float64), d["positions"][m].astype(np.float64)
        scores.append(f"task {task}: {ceiling(x, y, episode % 2 == 0):.3f}")
    print(job, len(d["tasks"]), "rows,", ", ".join(scores))
