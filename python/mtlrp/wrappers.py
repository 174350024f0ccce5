"""Gymnasium wrappers around mtlrp encoders."""
import gymnasium
import numpy as np
from gymnasium import spaces


class EncodedObservation(gymnasium.ObservationWrapper):
    """Replaces each observation by the learned state of the detected task, followed by the
    detected task (the most active gate) as a one-hot vector: ``[s_1 … s_M, 0 … 1 … 0]`` of
    length M + T (``one_hot=False``: the state alone). The encoder is frozen: the
    pretrained-feature-extractor pattern for any agent (Stable-Baselines3, your own PyTorch).
    """

    def __init__(self, env, encoder, one_hot=True):
        super().__init__(env)
        self.encoder = encoder
        self.one_hot = one_hot
        size = encoder.state_dim + (encoder.n_gates if one_hot else 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)

    def observation(self, observation):
        states, gates = self.encoder.encode(observation)
        state = np.asarray(states, dtype=np.float32)
        if not self.one_hot:
            return state
        detected = np.zeros(self.encoder.n_gates, dtype=np.float32)
        detected[int(np.argmax(gates))] = 1.0
        return np.concatenate([state, detected])
