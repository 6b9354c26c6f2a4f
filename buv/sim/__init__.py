"""The BUV simulator: batched planar plant, target motion and camera. No RL in here."""

from buv.lazy import lazy_names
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


# the simulator pulls in torch: imported on first use, so that the schema (buv.config)
# reads the configs without it
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = [
    "BUVSimulator", "CameraConfig", "RandomizationConfig", "SimConfig", "TARGET_KINDS",
    "TargetConfig", "TargetMotion", "VehicleParams", "in_view",
]
