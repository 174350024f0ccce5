"""The slot-car simulator of `mtlrp collect` as a `gymnasium.Env`."""
import json

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _native


class SlotCarEnv(gymnasium.Env):
    """MT-LRP's multi-task slot-car racing (the paper's §5.1), one episode at a time.

    Keyword arguments are the keys of a config's ``[env]`` section (``n_cars=3``,
    ``cue="dynamic"``, ``episode_steps=100``, …; a nested table such as ``track`` replaces the
    whole table), laid over ``config`` (a config file; none: the defaults), and validated as
    ``mtlrp`` validates a config file.

    Observations are the simulator's ``image_size × image_size`` RGB frames, float32 in [0, 1]
    (the values mtlrp trains on); actions index ``velocities``. An episode is truncated after
    ``episode_steps`` steps; the track has no terminal state.

    Episodes are numbered from the last ``reset(seed=S)``: episode i drives task i mod n_tasks
    (the rounds of one episode per task of ``mtlrp collect``) from the seed ``mtlrp collect
    --seed S`` gives it, so the same actions give ``collect``'s rows exactly.
    ``reset(options={"task": k})`` picks the task instead. ``info`` has the hidden ``task``, the
    controlled car's ``position`` (x, y) and lap ``progress``, the uncontrolled cars'
    ``distractors``, the ``episode`` index, and after a step whether the car ``crashed``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode=None, config=None, **env):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._sim = _native.SlotCar(None if config is None else str(config), json.dumps(env))
        side = self._sim.image_size
        self.observation_space = spaces.Box(0.0, 1.0, (side, side, 3), np.float32)
        self.action_space = spaces.Discrete(self._sim.n_actions)
        self.n_tasks = self._sim.n_tasks
        self.velocities = self._sim.velocities
        self.scenario = self._sim.scenario
        self._run_seed = None
        self._episode = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._run_seed, self._episode = int(seed), 0
        elif self._run_seed is None:
            self._run_seed, self._episode = int(self.np_random.integers(2**63)), 0
        else:
            self._episode += 1
        task = (options or {}).get("task", self._episode % self.n_tasks)
        obs = self._sim.reset(int(task), _native.derive_seed(self._run_seed, self._episode, 0))
        return obs, self._info()

    def step(self, action):
        obs, reward, crashed, done = self._sim.step(int(action))
        info = self._info()
        info["crashed"] = crashed
        return obs, reward, False, done, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self._sim.render_high()
        return None

    def _info(self):
        info = self._sim.truth()
        info["episode"] = self._episode
        return info
