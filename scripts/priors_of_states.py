"""Eq. 1's robotic priors of given states, and of the affine image of the true position that
best fits them: does the objective prefer the learned states or a straightened copy of them?

    mtlrp encode --encoder CKPT --data DATA.npz --out STATES.npz
    python3 scripts/priors_of_states.py DATA.npz STATES.npz [CAUSALITY_WEIGHT]

The four priors (weighted: ω_t = 1, ω_p = 5, ω_c = CAUSALITY_WEIGHT (default 2), ω_r = 5) are
averaged over fixed minibatches of 100 shuffled transitions, as the final training loss is. This
re-implements model/src/priors.rs in numpy for analysis only (the training uses the Rust). On
a checkpoint's states over all its rows it lies between the weighted prior terms that the
checkpoint's train_log.csv gives for its training and its validation split (dynamic cue,
8 000 rows: 1.61 here, 1.49 and 2.01 there). Task coherence depends on χ alone, which the
straightened states share, so it is left out. Printed per task: the affine R²
of the position from the states; then the terms of the learned states, of their per-task affine
image of the position (least squares of the states on [position, 1]), and of that image scaled
about its mean.
"""
import sys

import numpy as np

BATCH = 100


def transitions(data):
    """Rows t whose next row is in the same episode; the reward of t is rewards[t + 1]."""
    starts = data["episode_starts"]
    return np.array([t for t in range(len(starts) - 1) if not starts[t + 1]])


def priors(states, data, batches, weights):
    actions, rewards = data["actions"], data["rewards"]
    total = np.zeros(4)
    for b in batches:
        s, ds = states[b], states[b + 1] - states[b]
        norm = np.sqrt((ds**2).sum(1) + 1e-10)
        same = (actions[b][:, None] == actions[b][None, :]) & ~np.eye(len(b), dtype=bool)
        other = same & (rewards[b + 1][:, None] != rewards[b + 1][None, :])
        similarity = np.exp(-((s[:, None] - s[None, :]) ** 2).sum(2))
        total += [
            (ds**2).sum(1).mean(),
            ((norm[:, None] - norm[None, :]) ** 2)[same].mean(),
            similarity[other].mean() if other.any() else 0.0,
            (similarity * ((ds[:, None] - ds[None, :]) ** 2).sum(2))[same].mean(),
        ]
    return weights * total / len(batches)


def affine_fit(x, y):
    """Least-squares affine map of x onto y, evaluated at x."""
    x1 = np.c_[x, np.ones(len(x))]
    return x1 @ np.linalg.lstsq(x1, y, rcond=None)[0]


def r2(y, fit):
    return 1 - ((y - fit) ** 2).sum() / ((y - y.mean(0)) ** 2).sum()


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    data, states = np.load(sys.argv[1]), np.load(sys.argv[2])["states"].astype(np.float64)
    weights = np.array([1.0, 5.0, float(sys.argv[3]) if len(sys.argv) == 4 else 2.0, 5.0])
    positions, tasks = data["positions"].astype(np.float64), data["tasks"]
    if len(states) != len(tasks):
        sys.exit(f"{sys.argv[2]}: {len(states)} states for {len(tasks)} rows of {sys.argv[1]}")
    order = np.random.default_rng(0).permutation(transitions(data))
    batches = [order[k : k + BATCH] for k in range(0, len(order) - BATCH + 1, BATCH)]
    image, fits = np.empty_like(states), []
    for task in np.unique(tasks):
        m = tasks == task
        image[m] = affine_fit(positions[m], states[m])
        fits.append(f"{r2(positions[m], affine_fit(states[m], positions[m])):.3f}")
    print(f"{sys.argv[2]}: affine R² of the position per task {', '.join(fits)}")
    print("states                     temporal  proport.  causal.   repeat.   sum")
    centre = image.mean(0)
    rows = [("learned", states), ("their affine image", image)]
    rows += [(f"  image x {a}", centre + a * (image - centre)) for a in (0.8, 1.2, 1.5)]
    for name, s in rows:
        terms = priors(s, data, batches, weights)
        print(f"{name:<26} " + "  ".join(f"{v:8.4f}" for v in terms) + f"  {terms.sum():8.4f}")


main()
