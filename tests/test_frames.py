"""The frame primitives of buv.sim.frames: Fossen's rotation and angle wrap."""

import math

import pytest
import torch

from buv.sim.frames import body_to_world, ssa, world_to_body


def test_ssa_wraps_to_the_half_open_interval_and_keeps_the_angle():
    a = torch.linspace(-20, 20, 4001, dtype=torch.float64)
    w = ssa(a)
    assert (w >= -math.pi).all() and (w < math.pi).all()
    k = (a - w) / (2 * math.pi)  # a differs from its wrap by whole turns
    assert torch.allclose(k, k.round(), atol=1e-9)
    assert ssa(torch.tensor(math.pi)).item() == pytest.approx(-math.pi)
    assert ssa(torch.tensor(0.3)).item() == pytest.approx(0.3)


@pytest.mark.parametrize("psi, world, body", [
    (0.0, (1.0, 0.0), (1.0, 0.0)),             # heading north: north is ahead
    (math.pi / 2, (0.0, 1.0), (1.0, 0.0)),     # heading east: east is ahead
    (math.pi / 2, (1.0, 0.0), (0.0, -1.0)),    # heading east: north is to port (y < 0)
    (math.pi, (-1.0, 0.0), (1.0, 0.0)),        # heading south: south is ahead
])
def test_world_to_body_follows_fossens_convention(psi, world, body):
    xb, yb = world_to_body(torch.tensor(world[0]), torch.tensor(world[1]), torch.tensor(psi))
    assert (xb.item(), yb.item()) == pytest.approx(body, abs=1e-6)


def test_body_to_world_inverts_world_to_body_batched():
    g = torch.Generator().manual_seed(0)
    x, y, psi = (torch.randn(5, 7, generator=g, dtype=torch.float64) for _ in range(3))
    xw, yw = body_to_world(*world_to_body(x, y, psi), psi)
    assert torch.allclose(xw, x) and torch.allclose(yw, y)
    xb, yb = world_to_body(x, y, psi)
    assert torch.allclose(torch.hypot(xb, yb), torch.hypot(x, y))  # a rotation keeps lengths


def test_rotations_take_plain_floats_as_well():
    xw, yw = body_to_world(1.0, 0.0, math.pi / 2)
    assert (xw, yw) == pytest.approx((0.0, 1.0), abs=1e-12)
    assert world_to_body(xw, yw, math.pi / 2) == pytest.approx((1.0, 0.0), abs=1e-12)
