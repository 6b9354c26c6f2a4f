"""Conventional controllers: the PID supervisor of eq. 17 and its gain search."""

from buv.control.pid import GAIN_NAMES, PIDConfig, PIDSupervisor

__all__ = ["GAIN_NAMES", "PIDConfig", "PIDSupervisor"]
