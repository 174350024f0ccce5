"""mtlrp from Python: MT-LRP's slot-car simulator as a Gymnasium environment, encoder
checkpoints and saved agents in numpy, a wrapper that gives an agent the learned state, and a
recorder that writes any Gymnasium environment's experience in mtlrp's dataset layout.

    import gymnasium, mtlrp
    env = gymnasium.make("mtlrp/SlotCar-v0", n_cars=2, cue="static")
    encoder = mtlrp.Encoder.load("my-encoder")          # a checkpoint folder of `mtlrp train`
    env = mtlrp.wrappers.EncodedObservation(env, encoder)
    mtlrp.record(["Acrobot-v1", "Pendulum-v1"], episodes=20, out="data.npz", size=16, ...)

The heavy parts are mtlrp's own Rust code (`mtlrp._native`); this package converts arrays.
"""
import gymnasium

from . import wrappers
from ._native import derive_seed
from .agent import Agent
from .encoder import Encoder
from .env import SlotCarEnv
from .record import record

__all__ = ["Agent", "Encoder", "SlotCarEnv", "derive_seed", "record", "wrappers"]

if "mtlrp/SlotCar-v0" not in gymnasium.registry:
    gymnasium.register("mtlrp/SlotCar-v0", entry_point="mtlrp.env:SlotCarEnv")
