"""The Gymnasium environment: Gymnasium's own checker, and equality with `mtlrp collect`."""
import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mtlrp


@pytest.mark.parametrize("keys", [{}, {"cue": "dynamic"}, {"n_cars": 3}])
def test_the_environment_passes_gymnasiums_checker(keys):
    env = gymnasium.make("mtlrp/SlotCar-v0", render_mode="rgb_array", **keys)
    check_env(env.unwrapped, skip_render_check=False)
    obs, info = env.reset(seed=3)
    assert obs.shape == (16, 16, 3) and obs.dtype == np.float32
    assert env.action_space.n == len(env.unwrapped.velocities)
    assert info["task"] == 0 and len(info["distractors"]) == env.unwrapped.n_tasks - 1
    assert env.render().shape[2] == 3


def test_an_episode_is_truncated_after_episode_steps():
    env = mtlrp.SlotCarEnv(episode_steps=7)
    env.reset(seed=1)
    ends = [env.step(0)[2:4] for _ in range(7)]
    assert ends == [(False, False)] * 6 + [(False, True)]


def test_bad_keys_are_errors_naming_the_key():
    with pytest.raises(ValueError, match="env.n_cars"):
        mtlrp.SlotCarEnv(n_cars=9)
    with pytest.raises(ValueError, match="unknown field `n_car`"):
        mtlrp.SlotCarEnv(n_car=2)


@pytest.mark.parametrize("keys", [[], ["--config", "configs/two-cars-dynamic.toml"]])
def test_episodes_equal_mtlrp_collect_row_for_row(cli, tmp_path, keys):
    cli("collect", *keys, "--episodes-per-task", 2, "--seed", 7, "--out", tmp_path)
    data = np.load(tmp_path / "dataset.npz")
    config = keys[1] if keys else None
    env = mtlrp.SlotCarEnv(config=None if config is None else str(mtlrp_root() / config))
    starts = np.flatnonzero(data["episode_starts"])
    ends = list(starts[1:]) + [len(data["actions"])]
    for episode, (start, end) in enumerate(zip(starts, ends)):
        obs, info = env.reset(seed=7) if episode == 0 else env.reset()
        for row in range(start, end):
            assert np.array_equal(obs.reshape(-1), data["observations"][row]), (episode, row)
            assert info["task"] == data["tasks"][row]
            np.testing.assert_allclose(info["position"], data["positions"][row], rtol=0, atol=1e-6)
            if row > start:
                assert np.float32(reward) == data["rewards"][row], (episode, row)
            obs, reward, _, truncated, info = env.step(int(data["actions"][row]))
        assert truncated


def mtlrp_root():
    from conftest import ROOT

    return ROOT
