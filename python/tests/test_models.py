"""Encoders and agents from Python equal `mtlrp encode` and `mtlrp act`; the wrapper gives the
encoder's state of the detected task."""
import numpy as np
import pytest

import mtlrp


@pytest.fixture(scope="module")
def trained(cli, tmp_path_factory):
    """A dataset, an MT-LRP and an LRP checkpoint trained briefly on it, and an agent of each."""
    d = tmp_path_factory.mktemp("trained")
    cli("collect", "--episodes-per-task", 4, "--seed", 2, "--out", d)
    data = d / "dataset.npz"
    for method in ["mtlrp", "lrp"]:
        cli("train", "--method", method, "--data", data, "--out", d / method, "--epochs", 2)
        cli("export", "--encoder", d / method)
        cli("encode", "--encoder", d / method, "--data", data, "--out", d / f"{method}-states.npz")
        cli("rl", "--data", data, "--encoder", d / method, "--no-eval", "--out", d / f"{method}-agent")
        cli("act", "--agent", d / f"{method}-agent/agent.json", "--data", data, "--out", d / f"{method}-act.npz")
    return d


@pytest.mark.parametrize("method", ["mtlrp", "lrp"])
def test_an_encoder_gives_the_states_and_gates_of_mtlrp_encode(trained, method):
    obs = np.load(trained / "dataset.npz")["observations"]
    cli_out = np.load(trained / f"{method}-states.npz")
    for path in [trained / method, trained / method / "encoder.safetensors"]:
        states, gates = mtlrp.Encoder.load(path).encode(obs)
        scale = np.abs(cli_out["states"]).max()
        assert states.shape == cli_out["states"].shape and scale > 0
        assert np.abs(states - cli_out["states"]).max() <= 1e-6 * max(scale, 1.0), path
        assert np.abs(gates - cli_out["gates"]).max() <= 1e-6, path
    native = mtlrp.Encoder.load(trained / method)
    states, gates = native.encode(obs)
    one_state, one_gates = native.encode(obs[5].reshape(16, 16, 3))
    assert np.array_equal(one_state, states[5]) and np.array_equal(one_gates, gates[5])
    batch_states, batch_gates = native.encode(obs[5].reshape(1, 16, 16, 3))
    assert batch_states.shape == (1, states.shape[1]) and np.array_equal(batch_states[0], states[5])
    assert batch_gates.shape == (1, gates.shape[1])


@pytest.mark.parametrize("method", ["mtlrp", "lrp"])
def test_an_agent_acts_as_mtlrp_act(trained, method):
    data = np.load(trained / "dataset.npz")
    cli_out = np.load(trained / f"{method}-act.npz")
    agent = mtlrp.Agent.load(trained / f"{method}-agent/agent.json")
    decided = agent.decide(data["observations"])
    for name in ["actions", "gates"]:
        assert np.array_equal(decided[name], cli_out[name]), name
    for name in ["q_values", "states"]:
        assert np.abs(decided[name] - cli_out[name]).max() <= 1e-6 * max(np.abs(cli_out[name]).max(), 1.0), name
    assert agent.act(data["observations"][3].reshape(16, 16, 3)) == cli_out["actions"][3]


def test_the_wrapper_gives_the_detected_tasks_state_and_a_one_hot_gate(trained):
    encoder = mtlrp.Encoder.load(trained / "mtlrp")
    raw = mtlrp.SlotCarEnv()
    env = mtlrp.wrappers.EncodedObservation(mtlrp.SlotCarEnv(), encoder)
    assert env.observation_space.shape == (encoder.state_dim + encoder.n_gates,)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        frame, _ = raw.reset(seed=seed)
        for _ in range(5):
            states, gates = encoder.encode(frame)
            m = encoder.state_dim
            assert np.allclose(obs[:m], states, atol=1e-6)
            assert obs[m:].sum() == 1.0 and obs[m + int(np.argmax(gates))] == 1.0
            obs, *_ = env.step(4)
            frame, *_ = raw.step(4)
