"""Conventional controllers: the PID supervisor of eq. 17 and its gain search."""

from buv.control.pid import GAIN_NAMES, PIDConfig, PIDSupervisor, make_pid

__all__ = ["GAIN_NAMES", "PIDConfig", "PIDSupervisor", "make_pid"]
