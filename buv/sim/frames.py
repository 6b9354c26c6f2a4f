"""Planar frame primitives, written once: the rotation between the world frame and a vehicle's
body frame, and the angle wrap.

Fossen's conventions (*Handbook of Marine Craft Hydrodynamics and Motion Control*; his Python
``gnc`` library calls the 3-D rotation ``Rzyx`` and the wrap ``ssa``), seen from above: world x
north, y east; body x forward, y starboard; the heading ``psi`` [rad] is positive clockwise, and
``R(psi)`` maps body-frame vectors to world-frame ones (``eta_dot = R(psi) nu``):

    R(psi) = [[cos psi, -sin psi],        world = R(psi) body,     body = R(psi)^T world.
              [sin psi,  cos psi]],

Every function works elementwise on tensors of any (broadcastable) shape, so a batch of vehicles
is one call; the rotations also take plain floats (for drawing one vehicle).
"""

from __future__ import annotations

import math

import torch


def ssa(angle: torch.Tensor) -> torch.Tensor:
    """The smallest signed angle: ``angle`` [rad] wrapped to [-pi, pi) (Fossen's ``ssa``)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def _cos_sin(psi):
    if isinstance(psi, torch.Tensor):
        return torch.cos(psi), torch.sin(psi)
    return math.cos(psi), math.sin(psi)


def body_to_world(x, y, psi):
    """``R(psi) [x, y]``: a body-frame vector (e.g. the velocity ``u, v``) in the world frame."""
    cos, sin = _cos_sin(psi)
    return x * cos - y * sin, x * sin + y * cos


def world_to_body(x, y, psi):
    """``R(psi)^T [x, y]``: a world-frame vector (e.g. the vehicle-to-target offset) in the body
    frame of a vehicle with heading ``psi``."""
    cos, sin = _cos_sin(psi)
    return cos * x + sin * y, -sin * x + cos * y


__all__ = ["body_to_world", "ssa", "world_to_body"]
