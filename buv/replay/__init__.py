"""The experience database D of Algorithm 1: prioritized (eq. 16) or uniform replay, and n-step
transitions (``buffer``); ``config`` holds its part of the training schema."""

from buv.lazy import lazy_names
from buv.replay.config import REPLAY_KINDS, ReplayConfig

_LAZY = {name: "buv.replay.buffer" for name in (
    "PRIORITY_KEY", "STEPS_KEY", "NStepReturns", "make_n_step", "make_replay_buffer")}


# the buffers pull in torch and TorchRL: imported on first use, so that the schema
# (buv.config) reads ReplayConfig without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = ["PRIORITY_KEY", "REPLAY_KINDS", "STEPS_KEY", "NStepReturns", "ReplayConfig",
           "make_n_step", "make_replay_buffer"]
