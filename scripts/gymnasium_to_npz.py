"""Converts Gymnasium-style buffers into mtlrp's dataset layout (README, "Your own data"), one
task per input file.

    python3 scripts/gymnasium_to_npz.py cartpole.npz mountaincar.npz --out my.npz [--size 16]

Each input is an .npz of the steps of one or more episodes, in the order they were taken, as a
Gymnasium loop records them (`obs, reward, terminated, truncated, info = env.step(action)`):

    obs (or observations)          [n, ...]  the observation step t started from
    action (or actions)            [n]       the action of step t
    reward (or rewards)            [n]       the reward step t returned
    terminated, truncated          [n]       whether step t ended its episode (or one `dones`)
    next_obs (or next_observations), optional: the observation step t ended in

mtlrp stores the reward that followed the action of row t in row t + 1, so each episode's
rewards move down one row, and its first row gets 0. Without `next_obs` an episode's last
reward has no row to go to and is dropped (its transition is lost); with it, the episode's
final observation becomes one more row. The last step of a file ends its episode. Images stay
uint8 (mtlrp scales them to [0, 1]); `--size S` shrinks [n, H, W, C] images to S × S by
averaging blocks (H and W multiples of S) or else by taking every (H / S)-th pixel. Needs numpy.
"""
import argparse
import os
import sys

import numpy as np


def first_of(buffer, names, path, required=True):
    for name in names:
        if name in buffer:
            return np.asarray(buffer[name])
    if required:
        sys.exit(f"error: {path}: no array {' or '.join(names)} (the file has: {', '.join(buffer.files)})")
    return None


def episode_ends(buffer, n, path):
    """Whether step t ended its episode; the file's last step always does."""
    dones = first_of(buffer, ["dones", "done"], path, required=False)
    if dones is None:
        terminated = first_of(buffer, ["terminated"], path)
        truncated = first_of(buffer, ["truncated"], path)
        dones = np.logical_or(terminated, truncated)
    ends = np.asarray(dones, dtype=bool).reshape(-1)
    if len(ends) != n:
        sys.exit(f"error: {path}: the episode ends have {len(ends)} rows, `obs` has {n}")
    ends = ends.copy()
    ends[-1] = True
    return ends


def shrink(images, size, path):
    """[n, H, W, C] images to [n, size, size, C]."""
    if images.ndim != 4:
        sys.exit(f"error: {path}: --size needs images shaped [n, H, W, C], got shape {list(images.shape)}")
    n, h, w, c = images.shape
    if (h, w) == (size, size):
        return images
    if h % size == 0 and w % size == 0:
        blocks = images.reshape(n, size, h // size, size, w // size, c).astype(np.float64).mean(axis=(2, 4))
        return np.rint(blocks).astype(images.dtype) if images.dtype == np.uint8 else blocks.astype(images.dtype)
    rows = (np.arange(size) * h) // size
    cols = (np.arange(size) * w) // size
    return images[:, rows][:, :, cols]


def convert(path, task, size):
    """The rows of one buffer in mtlrp's layout, all of task `task`."""
    buffer = np.load(path)
    obs = first_of(buffer, ["obs", "observations"], path)
    actions = first_of(buffer, ["action", "actions"], path).reshape(-1)
    rewards = first_of(buffer, ["reward", "rewards"], path).reshape(-1)
    next_obs = first_of(buffer, ["next_obs", "next_observations"], path, required=False)
    n = len(obs)
    for name, array in [("action", actions), ("reward", rewards)] + ([("next_obs", next_obs)] * (next_obs is not None)):
        if len(array) != n:
            sys.exit(f"error: {path}: `{name}` has {len(array)} rows, `obs` has {n}")
    if size:
        obs = shrink(obs, size, path)
        next_obs = None if next_obs is None else shrink(next_obs, size, path)
    ends = episode_ends(buffer, n, path)
    out = {"observations": [], "actions": [], "rewards": [], "episode_starts": []}
    start = 0
    for end in np.flatnonzero(ends):
        steps = np.arange(start, end + 1)
        out["observations"].append(obs[steps])
        out["actions"].append(actions[steps])
        out["rewards"].append(np.concatenate([[0.0], rewards[steps[:-1]]]))
        out["episode_starts"].append(np.arange(len(steps)) == 0)
        if next_obs is not None:
            out["observations"].append(next_obs[end : end + 1])
            out["actions"].append(np.zeros(1, dtype=actions.dtype))  # no transition starts there
            out["rewards"].append(rewards[end : end + 1])
            out["episode_starts"].append(np.zeros(1, dtype=bool))
        start = end + 1
    rows = {name: np.concatenate(parts) for name, parts in out.items()}
    rows["tasks"] = np.full(len(rows["actions"]), task, dtype=np.int64)
    return rows, int(ends.sum())


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("buffers", nargs="+", help="Gymnasium-style .npz buffers, one task each (in order: 0, 1, …)")
    parser.add_argument("--out", required=True, help="the dataset .npz to write")
    parser.add_argument("--size", type=int, default=0, help="shrink [n, H, W, C] images to SIZE × SIZE")
    args = parser.parse_args()
    parts = []
    for task, path in enumerate(args.buffers):
        rows, episodes = convert(path, task, args.size)
        print(f"{path}: task {task}, {episodes} episodes, {len(rows['actions'])} rows")
        parts.append(rows)
    shapes = {p["observations"].shape[1:] for p in parts}
    if len(shapes) > 1:
        sys.exit(f"error: the buffers' observations differ in shape: {sorted(shapes)} (--size makes them equal)")
    data = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    data["actions"] = data["actions"].astype(np.int64)
    data["rewards"] = data["rewards"].astype(np.float32)
    if data["observations"].dtype != np.uint8:
        data["observations"] = data["observations"].astype(np.float32)
    # Written beside the output and renamed over it: a kill leaves no half-written dataset.
    partial = args.out + ".partial"
    with open(partial, "wb") as f:
        np.savez_compressed(f, **data)
    os.replace(partial, args.out)
    print(f"wrote {args.out}: {len(data['actions'])} rows, observations {list(data['observations'].shape)}")


if __name__ == "__main__":
    main()
