"""kNN-TD on the slot cars from Python, twice: on the state of an MT-LRP encoder and on raw
pixels, beside a random driver.

    python examples/python/slot_car.py [--mtlrp PATH] [--out DIR] [--episodes-per-task 40]

1. records random driving in `mtlrp/SlotCar-v0` (two cars, the static cue) with `mtlrp.record`;
2. trains an MT-LRP encoder on it with `mtlrp train` (the gate is never told the task);
3. learns kNN-TD policies with `mtlrp rl --no-eval`, once on the encoder's states and once on
   the raw pixels;
4. drives each agent greedily in the Gymnasium environment and prints the mean return per
   episode, with the encoder's view of the first steps through `EncodedObservation`.
"""
import argparse
import shutil
import subprocess
import time
from pathlib import Path

import gymnasium
import numpy as np

import mtlrp


def drive(env, act, episodes, seed):
    """Mean and standard error of the return of `act(obs)` over `episodes` greedy episodes."""
    returns = []
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        if episode > 0:
            obs, _ = env.reset()
        total, done = 0.0, False
        while not done:
            action = act(obs)
            if action < 0:  # the detected task had no training transitions: drive at random
                action = int(rng.integers(env.action_space.n))
            obs, reward, terminated, truncated, _ = env.step(action)
            total, done = total + reward, terminated or truncated
        returns.append(total)
    return np.mean(returns), np.std(returns, ddof=1) / np.sqrt(len(returns))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mtlrp", default=shutil.which("mtlrp") or "target/release/mtlrp", help="the mtlrp binary")
    parser.add_argument("--out", default="artifacts/python-example", help="output folder")
    parser.add_argument("--episodes-per-task", type=int, default=40, help="recorded episodes per task")
    parser.add_argument("--test-episodes", type=int, default=20, help="greedy test episodes per agent")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run = lambda *a: subprocess.run([args.mtlrp, *map(str, a)], check=True, capture_output=True, text=True)
    started = time.time()

    env = gymnasium.make("mtlrp/SlotCar-v0", n_cars=2, cue="static")
    tasks = env.unwrapped.n_tasks
    data = mtlrp.record([env], episodes=tasks * args.episodes_per_task, out=out / "data.npz", seed=1)
    print(f"recorded {len(data['actions'])} rows of random driving ({tasks} tasks)")
    run("train", "--data", out / "data.npz", "--out", out / "encoder", "--force")
    run("rl", "--data", out / "data.npz", "--encoder", out / "encoder", "--no-eval", "--out", out / "agent-mtlrp")
    run("rl", "--data", out / "data.npz", "--baseline", "raw", "--no-eval", "--out", out / "agent-raw")

    encoder = mtlrp.Encoder.load(out / "encoder")
    wrapped = mtlrp.wrappers.EncodedObservation(gymnasium.make("mtlrp/SlotCar-v0"), encoder)
    state, _ = wrapped.reset(seed=3)
    print(f"EncodedObservation: the state of the detected task and the gate, one-hot: {np.round(state, 3)}")

    results = {}
    for name in ["mtlrp", "raw"]:
        agent = mtlrp.Agent.load(out / f"agent-{name}" / "agent.json")
        results[name] = drive(env, agent.act, args.test_episodes, seed=100)
    results["random"] = drive(env, lambda obs: -1, args.test_episodes, seed=100)
    for name, (mean, sem) in results.items():
        print(f"{name:>7}: mean return {mean:8.2f} ± {sem:.2f} (s.e., {args.test_episodes} episodes)")
    print(f"done in {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
