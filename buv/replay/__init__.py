"""The experience database D of Algorithm 1: prioritized (eq. 16) or uniform replay, and n-step
transitions (``buffer``); ``config`` holds its part of the training schema."""

from buv.replay.config import REPLAY_KINDS, ReplayConfig

_LAZY = {name: "buv.replay.buffer" for name in (
    "PRIORITY_KEY", "STEPS_KEY", "NStepReturns", "make_n_step", "make_replay_buffer")}


def __getattr__(name: str):
    # the buffers pull in torch and TorchRL: imported on first use, so that the schema
    # (buv.config) reads ReplayConfig without them
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'buv.replay' has no attribute {name!r}")


__all__ = ["PRIORITY_KEY", "REPLAY_KINDS", "STEPS_KEY", "NStepReturns", "ReplayConfig",
           "make_n_step", "make_replay_buffer"]
