"""The stereo camera's detection region (Fig. 3), reduced to a wedge in the plane."""

from __future__ import annotations

import math

import torch

from buv.sim.params import CameraConfig


def in_view_polar(rng: torch.Tensor, bearing: torch.Tensor, cam: CameraConfig) -> torch.Tensor:
    """``in_view`` from a range [m] and bearing [rad] the caller already has (no second atan2)."""
    return (rng >= cam.min_range) & (rng <= cam.max_range) & (
        bearing.abs() <= math.radians(cam.half_angle_deg))


def in_view(target_body: torch.Tensor, cam: CameraConfig) -> torch.Tensor:
    """Whether a target at body-frame position ``target_body`` [..., 2] (m) is seen: its range is in
    [min_range, max_range] and its bearing within +-half_angle of straight ahead."""
    x, y = target_body[..., 0], target_body[..., 1]
    return in_view_polar(torch.hypot(x, y), torch.atan2(y, x), cam)
