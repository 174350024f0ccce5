"""Records the experience of Gymnasium environments in mtlrp's dataset layout (README, "Your own
data"), one environment a task, ready for ``mtlrp check`` and ``mtlrp train``."""
import os

import gymnasium
import numpy as np
from gymnasium import spaces

from ._native import derive_seed


def area_resize(image, size):
    """An [H, W, C] image to [size, size, C] by area averaging (each output pixel the mean of the
    input area it covers, fractions included), in float64."""
    image = np.asarray(image, dtype=np.float64)
    if image.ndim == 2:
        image = image[:, :, None]
    h, w = image.shape[:2]
    rows, cols = _area_weights(h, size), _area_weights(w, size)
    across = np.tensordot(rows, image, axes=(1, 0))  # [size, W, C]
    return np.tensordot(across, cols, axes=(1, 1)).transpose(0, 2, 1)  # [size, size, C]


def _area_weights(n, size):
    """[size, n]: the share of input pixel y in output bin i (rows sum to 1)."""
    edges = np.arange(n + 1) * (size / n)  # input pixel edges in output units
    lo, hi = edges[:-1], edges[1:]
    bins = np.arange(size)[:, None]
    overlap = np.clip(np.minimum(hi, bins + 1) - np.maximum(lo, bins), 0.0, None)
    return overlap / overlap.sum(axis=1, keepdims=True)


def record(envs, episodes, out, size=16, policy=None, state=None, action_values=None, max_steps=None, seed=0):
    """Runs each of ``envs`` (``gymnasium.Env`` objects, or ids for ``gymnasium.make``) as a task
    for ``episodes`` rounds of one episode each, and writes ``out`` (.npz, atomically).

    - Observations: an environment whose observations are images [H, W, 3] gives those;
      any other is rendered (``render_mode="rgb_array"``). Both are shrunk to ``size × size``
      by area averaging and stored as float32 in [0, 1].
    - Actions: ``policy(obs, info, env) -> action`` (default: uniformly random from the seeded
      action space). A ``Discrete`` action is stored as itself; a continuous one needs
      ``action_values`` (a list of the env's actions, or a dict from env index to one): the
      policy then returns an index into it, and the index is stored.
    - ``rewards[t]`` is the reward that followed ``actions[t - 1]`` (0 on an episode's first
      row); each episode's final observation is one more row, so that no transition is lost.
    - ``tasks``: ``info["task"]`` where the environment gives it (mtlrp's slot cars), else the
      environment's index. ``positions`` [n, d] (1 ≤ d ≤ 64, one d for all rows): ``state(env, obs, info)``
      where given, else ``info["position"]`` where every row has one.
    - ``max_steps`` truncates longer episodes; ``seed`` seeds each environment's first reset
      and its action sampler, once (a multi-task env such as ``mtlrp/SlotCar-v0`` then goes
      through its tasks in turn: give it ``episodes`` = tasks × episodes per task).

    Returns a dict of the arrays written.
    """
    envs = [gymnasium.make(e, render_mode="rgb_array") if isinstance(e, str) else e for e in envs]
    values = [action_values.get(i) if isinstance(action_values, dict) else action_values for i in range(len(envs))]
    values = [None if isinstance(e.action_space, spaces.Discrete) else v for e, v in zip(envs, values)]
    choices = [_action_choices(env, i, v, seed) for i, (env, v) in enumerate(zip(envs, values))]
    rows = {"observations": [], "actions": [], "rewards": [], "episode_starts": [], "tasks": [], "positions": []}
    for round_ in range(episodes):
        for index, env in enumerate(envs):
            # Seeded once, as Gymnasium recommends: later episodes continue the env's own
            # random stream (mtlrp's slot cars then go on to their next task).
            obs, info = env.reset(seed=derive_seed(int(seed), index, 2)) if round_ == 0 else env.reset()
            episode = (env, index, values[index], choices[index])
            _episode(episode, obs, info, size, policy, state, max_steps, rows)
    data = {
        "observations": np.stack(rows["observations"]).astype(np.float32),
        "actions": np.asarray(rows["actions"], dtype=np.int64),
        "rewards": np.asarray(rows["rewards"], dtype=np.float32),
        "episode_starts": np.asarray(rows["episode_starts"], dtype=bool),
        "tasks": np.asarray(rows["tasks"], dtype=np.int64),
    }
    if all(p is not None for p in rows["positions"]):
        widths = sorted({len(p) for p in rows["positions"]})
        if len(widths) > 1:
            raise ValueError(f"record: the true states have {widths} values in different rows; expected one width")
        data["positions"] = np.asarray(rows["positions"], dtype=np.float32)
    partial = str(out) + ".partial"
    with open(partial, "wb") as f:
        np.savez_compressed(f, **data)
    os.replace(partial, out)
    return data


def _action_choices(env, index, values, seed):
    """The recorded actions of env `index`: its own (Discrete), or indices into `values`."""
    if isinstance(env.action_space, spaces.Discrete):
        return spaces.Discrete(env.action_space.n, seed=derive_seed(int(seed), index, 3))
    if values is None:
        name = env.spec.id if env.spec else type(env).__name__
        raise ValueError(f"environment {index} ({name}): its actions are continuous; give action_values, "
                         "the actions to choose from")
    return spaces.Discrete(len(values), seed=derive_seed(int(seed), index, 3))


def _episode(episode, obs, info, size, policy, state, max_steps, rows):
    env, index, values, choices = episode
    reward, step = 0.0, 0
    while True:
        action = choices.sample() if policy is None else int(policy(obs, info, env))
        _row(env, index, obs, info, action, reward, step == 0, size, state, rows)
        obs, reward, terminated, truncated, info = env.step(action if values is None else _continuous(env, values[action]))
        step += 1
        if terminated or truncated or (max_steps is not None and step >= max_steps):
            _row(env, index, obs, info, 0, reward, False, size, state, rows)  # no transition starts here
            return


def _continuous(env, value):
    """One of `action_values` in the shape and dtype of the env's action space."""
    return np.asarray(value, dtype=env.action_space.dtype).reshape(env.action_space.shape)


def _row(env, index, obs, info, action, reward, start, size, state, rows):
    image = np.asarray(obs)
    if image.ndim != 3 or image.shape[2] != 3:
        image = env.render()
    image = image.astype(np.float64) / 255.0 if image.dtype == np.uint8 else image.astype(np.float64)
    rows["observations"].append(area_resize(image, size) if image.shape[:2] != (size, size) else image)
    rows["actions"].append(action)
    rows["rewards"].append(float(reward))
    rows["episode_starts"].append(start)
    rows["tasks"].append(int(info.get("task", index)))
    position = state(env, obs, info) if state is not None else info.get("position")
    rows["positions"].append(None if position is None else np.asarray(position, dtype=np.float64).reshape(-1))
