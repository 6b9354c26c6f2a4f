"""The BUV simulator: batched planar plant, target motion and camera. No RL in here."""

from buv.sim.params import (
    TARGET_KINDS,
    CameraConfig,
    RandomizationConfig,
    SimConfig,
    TargetConfig,
    VehicleParams,
)

_LAZY = {"BUVSimulator": "buv.sim.simulator", "TargetMotion": "buv.sim.target",
         "in_view": "buv.sim.camera"}


def __getattr__(name: str):
    # the simulator pulls in torch: imported on first use, so that the schema (buv.config)
    # reads the configs without it
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'buv.sim' has no attribute {name!r}")


__all__ = [
    "BUVSimulator", "CameraConfig", "RandomizationConfig", "SimConfig", "TARGET_KINDS",
    "TargetConfig", "TargetMotion", "VehicleParams", "in_view",
]
