"""Conventional controllers: the PID supervisor of eq. 17 and its gain search."""

from buv.control.config import GAIN_NAMES, PIDConfig

_LAZY = {"PIDSupervisor": "buv.control.pid", "make_pid": "buv.control.pid"}


def __getattr__(name: str):
    # the controller pulls in torch and TorchRL: imported on first use, so that the schema
    # (buv.config) reads PIDConfig without them
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'buv.control' has no attribute {name!r}")


__all__ = ["GAIN_NAMES", "PIDConfig", "PIDSupervisor", "make_pid"]
