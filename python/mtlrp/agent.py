"""Saved agents (``agent.json`` of ``mtlrp rl`` or an experiment) acting on observations."""
from pathlib import Path

import numpy as np

from . import _native


class Agent:
    """``act(obs)``: the greedy action of the detected task's kNN-TD policy, as ``mtlrp act``
    gives it (−1 where that task had no training transitions, so no policy)."""

    def __init__(self, inner):
        self._inner = inner
        self.method = inner.method

    @classmethod
    def load(cls, path, backend="ndarray"):
        """``agent.json``; the checkpoint it names is found relative to its folder."""
        return cls(_native.Agent(str(Path(path)), backend))

    def decide(self, observations, positions=None):
        """A dict of ``actions`` [n], ``q_values`` [n, actions], ``gates`` [n] (the detected
        task) and ``states`` [n, M] for observations [n, ...] (``positions`` [n, 2] only for a
        true-position agent)."""
        obs = np.asarray(observations)
        obs = obs.astype(np.float32) / 255.0 if obs.dtype == np.uint8 else obs.astype(np.float32, copy=False)
        rows = np.ascontiguousarray(obs.reshape(obs.shape[0], -1))
        pos = None if positions is None else np.ascontiguousarray(positions, dtype=np.float32).reshape(len(rows), -1)
        actions, q_values, gates, states = self._inner.decide(rows, pos)
        return {"actions": actions, "q_values": q_values, "gates": gates, "states": states}

    def act(self, observation):
        """The action for one observation (an int), or for a batch [n, ...] (an array)."""
        obs = np.asarray(observation)
        if obs.ndim in (1, 3):
            return int(self.decide(obs[None])["actions"][0])
        return self.decide(obs)["actions"]
