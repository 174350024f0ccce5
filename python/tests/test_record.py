"""The recorder: its layout worked out on a hand-made environment, and a round trip from two
Gymnasium classic-control environments through the command line."""
import json

import gymnasium
import numpy as np
from gymnasium import spaces

import mtlrp
from mtlrp.record import area_resize


class Counter(gymnasium.Env):
    """Observations are 4 × 4 frames filled with the step number / 10; the reward of a step
    is 10 × its action plus the step; episodes end after 3 steps."""

    observation_space = spaces.Box(0.0, 1.0, (4, 4, 3), np.float32)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.full((4, 4, 3), 0.0, np.float32), {"position": (0.0, 0.0)}

    def step(self, action):
        self.t += 1
        obs = np.full((4, 4, 3), self.t / 10, np.float32)
        return obs, 10.0 * action + self.t, self.t == 3, False, {"position": (self.t, -self.t)}


def test_a_recording_has_mtlrps_layout():
    actions = iter([1, 0, 1, 0, 0, 1])
    data = mtlrp.record([Counter(), Counter()], episodes=1, out="/tmp/counter.npz", size=2,
                        policy=lambda obs, info, env: next(actions))
    # Per episode 3 steps and the final observation: 4 rows; the second env is task 1.
    assert data["tasks"].tolist() == [0] * 4 + [1] * 4
    assert data["episode_starts"].tolist() == [True, False, False, False] * 2
    assert data["actions"].tolist() == [1, 0, 1, 0, 0, 0, 1, 0]
    # rewards[t] follows actions[t - 1]: 10·a + step.
    assert data["rewards"].tolist() == [0, 11, 2, 13, 0, 1, 2, 13]
    assert data["observations"].shape == (8, 2, 2, 3)
    np.testing.assert_allclose(data["observations"][:4, 0, 0, 0], [0.0, 0.1, 0.2, 0.3], atol=1e-7)
    assert data["positions"][3].tolist() == [3.0, -3.0]
    saved = np.load("/tmp/counter.npz")
    assert sorted(saved.files) == sorted(data)


def test_area_resizing_averages_the_covered_area():
    image = np.arange(9, dtype=np.float64).reshape(3, 3, 1)
    # 3 → 2: output bin 0 covers input pixels 0 and half of 1.
    small = area_resize(image, 2)[:, :, 0]
    w = np.array([[2 / 3, 1 / 3, 0], [0, 1 / 3, 2 / 3]])
    np.testing.assert_allclose(small, w @ image[:, :, 0] @ w.T)
    np.testing.assert_allclose(area_resize(np.ones((500, 500, 3)), 16), np.ones((16, 16, 3)))


def test_two_classic_control_environments_train_encode_and_act(cli, tmp_path):
    out = tmp_path / "classic.npz"
    torques = [-2.0, 0.0, 2.0]
    data = mtlrp.record(["Acrobot-v1", "Pendulum-v1"], episodes=4, out=out, size=16, action_values={1: torques},
                        max_steps=60, seed=5)
    assert set(data["tasks"].tolist()) == {0, 1} and data["observations"].shape[1:] == (16, 16, 3)
    assert data["actions"].max() <= 2 and len(data["actions"]) == 2 * 4 * 61
    said = cli("check", "--data", out)
    assert "rows per true task: 0: 244, 1: 244" in said and "every prior has pairs to learn from" in said, said
    cli("train", "--data", out, "--out", tmp_path / "enc", "--epochs", 3)
    cli("inspect", "--encoder", tmp_path / "enc", "--data", out, "--out", tmp_path / "inspect")
    gates = json.loads((tmp_path / "inspect/gates.json").read_text())
    assert gates["purity"] >= 0.95, gates  # the gate tells the two simulators apart
    cli("encode", "--encoder", tmp_path / "enc", "--data", out, "--out", tmp_path / "states.npz")
    cli("rl", "--data", out, "--encoder", tmp_path / "enc", "--no-eval", "--out", tmp_path / "agent")
    cli("act", "--agent", tmp_path / "agent/agent.json", "--data", out, "--out", tmp_path / "act.npz")
    states = np.load(tmp_path / "states.npz")["states"]
    acted = np.load(tmp_path / "act.npz")
    assert states.shape == (len(data["actions"]), 2) and np.isfinite(states).all()
    ours = mtlrp.Agent.load(tmp_path / "agent/agent.json").decide(data["observations"])
    assert np.array_equal(ours["actions"], acted["actions"])
    assert set(acted["actions"].tolist()) <= {-1, 0, 1, 2}
