"""Conventional controllers: the PID supervisor of eq. 17 and its gain search."""

from buv.control.config import GAIN_NAMES, PIDConfig
from buv.lazy import lazy_names

_LAZY = {"PIDSupervisor": "buv.control.pid", "make_pid": "buv.control.pid"}


# the controller pulls in torch and TorchRL: imported on first use, so that the schema
# (buv.config) reads PIDConfig without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = ["GAIN_NAMES", "PIDConfig", "PIDSupervisor", "make_pid"]
