"""Encoders: a checkpoint folder through mtlrp's own code, or an exported safetensors file in
numpy alone."""
from pathlib import Path

import numpy as np

from . import _native
from ._safetensors import SafetensorsEncoder


def observations_array(observations, n_inputs):
    """Observations as contiguous float32 rows in [0, 1] (uint8 scaled, as mtlrp reads uint8
    datasets), and whether one observation was given rather than a batch."""
    obs = np.asarray(observations)
    obs = obs.astype(np.float32) / 255.0 if obs.dtype == np.uint8 else obs.astype(np.float32, copy=False)
    # One observation: [d], [H, W] or [H, W, C]; a batch: [n, d] or [n, H, W, C], where a
    # leading 1 is a batch of one (as `Agent.act` reads it).
    single = obs.size == n_inputs and (obs.ndim in (1, 3) or (obs.ndim == 2 and obs.shape[0] != 1))
    rows = obs.reshape(1, -1) if single else obs.reshape(obs.shape[0], -1)
    if rows.shape[1] != n_inputs:
        raise ValueError(f"observations: the encoder takes {n_inputs} values per observation, got shape {list(obs.shape)}")
    return np.ascontiguousarray(rows), single


class Encoder:
    """An MT-LRP or LRP encoder: ``encode(obs) -> (states [n, M], gates χ [n, T])``, as
    ``mtlrp encode`` writes them (one observation in: one row out, without the batch axis)."""

    def __init__(self, inner):
        self._inner = inner
        self.state_dim = inner.state_dim
        self.n_gates = inner.n_gates
        self.n_inputs = inner.n_inputs

    @classmethod
    def load(cls, path, backend="ndarray"):
        """A checkpoint folder of ``mtlrp train`` (on ``backend``), or the ``.safetensors`` file
        of ``mtlrp export`` (numpy, float64)."""
        path = Path(path)
        if path.suffix == ".safetensors":
            return cls(SafetensorsEncoder(path))
        return cls(_native.Encoder(str(path), backend))

    def encode(self, observations):
        rows, single = observations_array(observations, self.n_inputs)
        states, gates = self._inner.encode(rows)
        return (states[0], gates[0]) if single else (states, gates)
