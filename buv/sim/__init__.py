"""The BUV simulator: batched planar plant, target motion and camera. No RL in here."""

from buv.sim.camera import in_view
from buv.sim.params import CameraConfig, RandomizationConfig, SimConfig, VehicleParams
from buv.sim.simulator import BUVSimulator
from buv.sim.target import TARGET_KINDS, TargetConfig, TargetMotion

__all__ = [
    "BUVSimulator", "CameraConfig", "RandomizationConfig", "SimConfig", "TARGET_KINDS",
    "TargetConfig", "TargetMotion", "VehicleParams", "in_view",
]
