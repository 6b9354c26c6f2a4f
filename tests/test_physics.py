"""Physics of the batched BUV simulator (buv.sim): the plant, fin lag, randomisation, targets, camera.

Frames (Fossen, seen from above): world x north, y east; body x forward, y starboard; psi and r
positive clockwise (to starboard). Fin 1 is the left (port) fin, fin 2 the right (starboard) one;
yaw moment N = d (T1 - T2), so a stronger left fin turns the vehicle right (r > 0).
"""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import buv
from buv.sim import (
    BUVSimulator,
    CameraConfig,
    RandomizationConfig,
    SimConfig,
    TargetConfig,
    TargetMotion,
    VehicleParams,
    in_view,
)
from buv.sim.dynamics import COEF, F1, F2, PSI, C, R, U, V, X, Y
from buv.validation import ConfigError

F64 = torch.float64


def make_sim(n: int, cfg: SimConfig | None = None, target: TargetConfig | None = None,
             pose=None, dtype=F64, generator=None) -> BUVSimulator:
    sim = BUVSimulator(cfg or SimConfig(), target or TargetConfig(), n, dtype=dtype)
    pose = torch.zeros(n, 3, dtype=dtype) if pose is None else torch.as_tensor(pose, dtype=dtype)
    sim.reset(torch.ones(n, dtype=torch.bool), pose, generator)
    return sim


def hold(sim: BUVSimulator, cmd, seconds: float) -> list[torch.Tensor]:
    """Step ``sim`` with the constant command ``cmd`` [N, 2] for ``seconds``; states after each step."""
    cmd = torch.as_tensor(cmd, dtype=sim.dtype)
    out = []
    for _ in range(round(seconds / sim.cfg.control_dt)):
        sim.step(cmd)
        out.append(sim.state.clone())
    return out


def wrap(a: torch.Tensor) -> torch.Tensor:
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def kinetic_energy(sim: BUVSimulator) -> torch.Tensor:
    c = sim.coef
    m33 = 1.0 / c[C["inv_m33"]]
    s = sim.state
    return 0.5 * (c[C["m11"]] * s[U] ** 2 + c[C["m22"]] * s[V] ** 2 + m33 * s[R] ** 2)


# --- free decay, straight runs and turns in place -------------------------------------------------

def test_zero_thrust_decays_to_rest_from_nonzero_velocity():
    u0 = torch.tensor([0.15, -0.15, 0.0, 0.0, 0.10, -0.05, 0.12])
    v0 = torch.tensor([0.0, 0.0, 0.05, 0.0, -0.04, 0.06, 0.03])
    r0 = torch.tensor([0.0, 0.0, 0.0, 0.4, 0.3, -0.4, -0.2])
    sim = make_sim(len(u0))
    sim.state[U], sim.state[V], sim.state[R] = u0.to(F64), v0.to(F64), r0.to(F64)
    energy = [kinetic_energy(sim)]
    for s in hold(sim, torch.zeros(len(u0), 2), 60.0):
        assert torch.isfinite(s).all()
        energy.append(kinetic_energy(sim))
    energy = torch.stack(energy)
    # Without thrust C(nu) is skew-symmetric (no work) and D(nu) dissipates: energy never rises.
    assert (energy[1:] <= energy[:-1] * (1 + 1e-9) + 1e-15).all()
    assert energy[-1].max() < 1e-4 * energy[0].min()
    u, v, r = sim.state[U].abs(), sim.state[V].abs(), sim.state[R].abs()
    assert u.max() < 1e-3 and v.max() < 1e-3, (u, v)  # m/s
    assert r.max() < 5e-3, r  # rad/s; yaw has the slowest linear decay, m33 / |N_r| = 15 s
    assert (sim.state[F1:F2 + 1] == 0).all()


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_equal_frequencies_go_straight(heading):
    cmd = torch.tensor([[1.0, 1.0], [-1.0, -1.0], [0.5, 0.5]])
    pose = torch.tensor([[0.3, -0.2, heading]] * 3, dtype=F64)
    sim = make_sim(3, pose=pose)
    for s in hold(sim, cmd, 30.0):
        assert s[V].abs().max() < 1e-12 and s[R].abs().max() < 1e-12
        assert wrap(s[PSI] - heading).abs().max() < 1e-12
    u = sim.state[U]
    assert u[0] > 0.1 and u[1] < -0.1 and 0 < u[2] < u[0]
    assert torch.isclose(u[0], -u[1], rtol=1e-9)  # forward and backward are symmetric (K_a = 0)
    # The displacement points along the heading (forward) or against it (backward).
    d = sim.state[X:Y + 1] - pose[:, :2].T
    along = math.cos(heading) * d[0] + math.sin(heading) * d[1]
    across = -math.sin(heading) * d[0] + math.cos(heading) * d[1]
    assert along[0] > 2.0 and along[1] < -2.0 and along[2] > 0.5
    assert across.abs().max() < 1e-9


def test_opposite_frequencies_turn_in_place():
    cmd = torch.tensor([[1.0, -1.0], [-1.0, 1.0], [0.4, -0.4]])
    pose = torch.tensor([[0.3, 0.2, math.pi]] * 3, dtype=F64)
    sim = make_sim(3, pose=pose)
    states = hold(sim, cmd, 20.0)
    for s in states:
        assert s[U].abs().max() < 1e-9 and s[V].abs().max() < 1e-9
        assert (s[X:Y + 1] - pose[:, :2].T).abs().max() < 1e-9
    r = sim.state[R]
    assert r[0] > 0.3, "f = (1, -1): the stronger left fin must turn the vehicle to starboard"
    assert r[1] < -0.3, "f = (-1, 1) must turn the vehicle to port"
    assert 0 < r[2] < r[0]
    assert torch.isclose(r[0], -r[1], rtol=1e-9)
    # Heading rises clockwise (to starboard) for r > 0: after the first second it has increased.
    psi_1s = states[3][PSI]
    assert wrap(psi_1s[0] - math.pi) > 0 > wrap(psi_1s[1] - math.pi)


def test_left_fin_alone_turns_to_starboard_and_curves_east():
    sim = make_sim(1)  # heading 0: facing north (world +x)
    states = hold(sim, [[1.0, 0.0]], 3.0)
    s = states[-1]
    assert s[R, 0] > 0 and s[PSI, 0] > 0 and s[U, 0] > 0
    assert s[Y, 0] > 0, "turning to starboard from heading north curves the path east (+y)"
    assert s[V, 0] < 0, "the centripetal coupling -m11 u r pushes the body to port while turning right"


def test_swapping_fin_commands_mirrors_trajectory():
    g = torch.Generator().manual_seed(1234)
    n, steps = 64, 120
    switch = torch.rand(steps, n, generator=g) < 0.15
    fresh = 2 * torch.rand(steps, n, 2, generator=g) - 1
    fresh = torch.where(torch.rand(steps, n, 1, generator=g) < 0.5, fresh.sign(), fresh)
    cmds, cmd = [], fresh[0]
    for k in range(steps):
        cmd = torch.where(switch[k, :, None], fresh[k], cmd)
        cmds.append(cmd)
    start = torch.tensor([[0.3, -0.2, 0.0]] * n, dtype=F64)
    a, b = make_sim(n, pose=start), make_sim(n, pose=start)
    for cmd in cmds:
        a.step(cmd.to(F64))
        b.step(cmd.flip(-1).to(F64))
        sa, sb = a.state, b.state
        tol = 1e-9
        assert (sa[X] - sb[X]).abs().max() < tol
        assert ((sa[Y] - start[0, 1]) + (sb[Y] - start[0, 1])).abs().max() < tol
        assert wrap(sa[PSI] + sb[PSI]).abs().max() < tol
        assert (sa[U] - sb[U]).abs().max() < tol
        assert (sa[V] + sb[V]).abs().max() < tol
        assert (sa[R] + sb[R]).abs().max() < tol
        assert (sa[F1] - sb[F2]).abs().max() < tol and (sa[F2] - sb[F1]).abs().max() < tol
    assert a.state[R].abs().max() > 0.1  # the sequences really did turn


def test_steady_state_figures_match_model_parameters():
    # docs/model.md's predictions: ~146 mm/s at (1, 1), ~22 deg/s at (1, -1), (1, 0): 50 mm/s at 17.5 deg/s.
    sim = make_sim(3)
    hold(sim, [[1.0, 1.0], [1.0, -1.0], [1.0, 0.0]], 60.0)
    u, r = sim.state[U], sim.state[R]
    assert 1000 * u[0] == pytest.approx(146, rel=0.05)
    assert math.degrees(r[1]) == pytest.approx(22, rel=0.05)
    assert 1000 * u[2] == pytest.approx(50, rel=0.05)
    assert math.degrees(r[2]) == pytest.approx(17.5, rel=0.05)
    # Top speed in closed form: 2 K_f = |X_u| u + |X_uu| u^2.
    p = VehicleParams()
    u_top = (p.x_u + math.sqrt(p.x_u ** 2 + 8 * p.k_f * -p.x_uu)) / (2 * -p.x_uu)
    assert float(u[0]) == pytest.approx(u_top, rel=1e-4)


# --- bounded, finite behaviour under arbitrary commands --------------------------------------------

# Bounds a little above the largest values measured over ~10^4 random command sequences
# (|u| 0.1456 m/s, |v| 0.044 m/s, |r| 0.407 rad/s with the default plant):
#   |u|: both fins at full thrust balance surge damping at the top speed 0.1456 m/s, and the
#        coupling m22 v r opposes u in a turn; 0.16 m/s is that speed + 10 %.
#   |v|: sway is driven only by the centripetal coupling -m11 u r; the quasi-steady balance at
#        u = 0.146, r = 0.41 gives at most 0.074 m/s, and in practice it stays below 0.045.
#   |r|: the fins alone spin it at 0.384 rad/s; the destabilising Munk moment adds ~6 % in the
#        worst transients; 0.45 rad/s leaves ~10 % above the measured 0.407.
U_MAX, V_MAX, R_MAX = 0.16, 0.06, 0.45


@settings(max_examples=8, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 31 - 1),
       log_switch=st.floats(-2.0, 0.0),
       bang_fraction=st.floats(0.0, 1.0))
def test_random_action_sequences_stay_finite_and_bounded(seed, log_switch, bang_fraction):
    """512 vehicles x 200 control steps (50 s) per example: each holds a command for a random time
    (switch probability per step from 10^log_switch to 1), bang-bang (-1, 0, 1) or uniform."""
    g = torch.Generator().manual_seed(seed)
    n, steps = 512, 200
    p_switch = 10 ** (log_switch * torch.rand(n, generator=g))
    bang = torch.rand(n, generator=g) < bang_fraction
    sim = make_sim(n, dtype=torch.float32)
    cmd = torch.zeros(n, 2)
    peak = torch.zeros(3)
    for _ in range(steps):
        new = 2 * torch.rand(n, 2, generator=g) - 1
        new = torch.where(bang[:, None], torch.randint(-1, 2, (n, 2), generator=g).float(), new)
        cmd = torch.where((torch.rand(n, generator=g) < p_switch)[:, None], new, cmd)
        sim.step(cmd)
        s = sim.state
        assert torch.isfinite(s).all()
        peak = torch.maximum(peak, s[U:R + 1].abs().amax(1))
        assert s[F1:F2 + 1].abs().max() <= 1.0 + 1e-6  # the lag never overshoots the command
        assert (s[PSI] >= -math.pi).all() and (s[PSI] <= math.pi).all()
    assert peak[0] <= U_MAX, peak
    assert peak[1] <= V_MAX, peak
    assert peak[2] <= R_MAX, peak


# --- fin lag ------------------------------------------------------------------------------------------

def test_fin_lag_is_first_order():
    cfg = SimConfig(control_dt=0.05, physics_dt=0.05)
    lag = cfg.vehicle.fin_lag
    sim = make_sim(1, cfg)
    states = hold(sim, [[1.0, -0.5]], 3.0)
    t = torch.arange(1, len(states) + 1, dtype=F64) * cfg.control_dt
    f1 = torch.stack([s[F1, 0] for s in states])
    f2 = torch.stack([s[F2, 0] for s in states])
    expected = 1 - torch.exp(-t / lag)
    assert (f1 - expected).abs().max() < 1e-5
    assert (f2 + 0.5 * expected).abs().max() < 1e-5
    assert (f1[1:] > f1[:-1]).all() and f1.max() < 1.0  # monotone, no overshoot
    # 63 % of the step (1 - 1/e) is reached at t = T_f, interpolating between RK4 samples.
    level = 1 - math.exp(-1)
    k = int(torch.nonzero(f1 >= level)[0])
    t63 = t[k - 1] + (level - f1[k - 1]) / (f1[k] - f1[k - 1]) * cfg.control_dt
    assert float(t63) == pytest.approx(lag, abs=2e-3)
    # At the default control period the fins reach only 1 - e^-0.5 = 39 % in the first step.
    sim = make_sim(1)
    sim.step(torch.tensor([[1.0, 1.0]], dtype=F64))
    assert float(sim.state[F1, 0]) == pytest.approx(1 - math.exp(-0.25 / lag), abs=1e-5)


def test_fin_lag_follows_each_vehicles_randomised_time_constant():
    cfg = SimConfig(control_dt=0.05, physics_dt=0.05,
                    randomization=RandomizationConfig(enabled=True))
    n = 32
    sim = make_sim(n, cfg, generator=torch.Generator().manual_seed(0))
    lag = 1.0 / sim.coef[C["inv_lag"]]
    states = hold(sim, torch.ones(n, 2), 1.0)
    t = torch.arange(1, len(states) + 1, dtype=F64)[:, None] * cfg.control_dt
    f1 = torch.stack([s[F1] for s in states])
    assert (f1 - (1 - torch.exp(-t / lag))).abs().max() < 1e-4
    assert lag.std() > 0.05


# --- domain randomisation ---------------------------------------------------------------------------

def test_parameter_randomisation_spreads_and_masks():
    rc = RandomizationConfig(enabled=True)
    n = 256
    sim = make_sim(n, SimConfig(randomization=rc), generator=torch.Generator().manual_seed(3))
    c, nom = sim.coef, sim.nominal
    p = VehicleParams()
    # Every vehicle is different.
    for name in ("kf1", "kf2", "du", "m22", "inv_lag"):
        assert torch.unique(c[C[name]]).numel() > n // 2, name
    # K_f: a common factor (+-30 %) times an independent per-fin mismatch (+-10 %).
    for name in ("kf1", "kf2"):
        ratio = c[C[name]] / nom[C[name]]
        assert ratio.min() >= (1 - rc.k_f) * (1 - rc.fin_mismatch) - 1e-6
        assert ratio.max() <= (1 + rc.k_f) * (1 + rc.fin_mismatch) + 1e-6
    mismatch = c[C["kf1"]] / c[C["kf2"]]
    assert mismatch.min() >= (1 - rc.fin_mismatch) / (1 + rc.fin_mismatch) - 1e-6
    assert mismatch.max() <= (1 + rc.fin_mismatch) / (1 - rc.fin_mismatch) + 1e-6
    assert (mismatch - 1).abs().max() > 0.05
    # Damping: one factor per vehicle on all six terms, within +-30 %.
    damp = c[C["du"]] / nom[C["du"]]
    assert damp.min() >= 1 - rc.damping - 1e-6 and damp.max() <= 1 + rc.damping + 1e-6
    assert damp.max() - damp.min() > rc.damping  # the draws really span the range
    for name in ("duu", "dv", "dvv", "dr", "drr"):
        assert torch.allclose(c[C[name]] / nom[C[name]], damp, rtol=1e-9), name
    # Added mass: one factor on X_udot, Y_vdot, N_rdot (the rigid-body mass is not randomised).
    am = (c[C["m11"]] - p.mass) / -p.x_udot
    assert am.min() >= 1 - rc.added_mass - 1e-6 and am.max() <= 1 + rc.added_mass + 1e-6
    assert torch.allclose((c[C["m22"]] - p.mass) / -p.y_vdot, am, rtol=1e-9)
    assert torch.allclose((1 / c[C["inv_m33"]] - p.inertia_z) / -p.n_rdot, am, rtol=1e-9)
    assert torch.allclose(c[C["inv_m11"]] * c[C["m11"]], torch.ones(n, dtype=F64))
    assert torch.allclose(c[C["inv_m22"]] * c[C["m22"]], torch.ones(n, dtype=F64))
    # Fin lag uniform in [fin_lag_min, fin_lag_max]; geometry and inflow loss untouched.
    lag = 1 / c[C["inv_lag"]]
    assert lag.min() >= rc.fin_lag_min - 1e-9 and lag.max() <= rc.fin_lag_max + 1e-9
    for name in ("d", "ka"):
        assert torch.equal(c[C[name]], nom[C[name]]), name
    assert c.shape == (len(COEF), n) and torch.isfinite(c).all()

    # A partial reset redraws exactly the masked vehicles.
    before = c.clone()
    mask = torch.zeros(n, dtype=torch.bool)
    mask[::3] = True
    sim.reset(mask, torch.zeros(n, 3, dtype=F64), torch.Generator().manual_seed(4))
    after = sim.coef
    assert torch.equal(after[:, ~mask], before[:, ~mask])
    changed = (after[:, mask] != before[:, mask])
    assert changed[C["kf1"]].all() and changed[C["du"]].all() and changed[C["inv_lag"]].all()


def test_parameter_randomisation_is_reproducible_and_off_by_default():
    cfg = SimConfig(randomization=RandomizationConfig(enabled=True))
    a = make_sim(16, cfg, generator=torch.Generator().manual_seed(9))
    b = make_sim(16, cfg, generator=torch.Generator().manual_seed(9))
    assert torch.equal(a.coef, b.coef)
    plain = make_sim(16, generator=torch.Generator().manual_seed(9))
    assert torch.equal(plain.coef, plain.nominal)
    assert torch.equal(plain.coef[:, 0:1].expand(-1, 16), plain.coef)


# --- target motion ------------------------------------------------------------------------------------

def test_static_target_stays_at_origin():
    sim = make_sim(8, target=TargetConfig(kind="static"), pose=torch.tensor([[0.3, 0.2, math.pi]] * 8))
    hold(sim, torch.ones(8, 2), 10.0)
    assert torch.equal(sim.target.pos, torch.zeros(8, 2, dtype=F64))
    assert torch.equal(sim.target.vel, torch.zeros(8, 2, dtype=F64))


def test_line_target_moves_at_configured_speed_in_a_straight_line():
    cfg = TargetConfig(kind="line", speed=0.03, direction_min_deg=-60.0, direction_max_deg=60.0)
    n, dt, steps = 64, 0.25, 80
    tm = TargetMotion(cfg, n, dtype=F64)
    tm.reset(torch.ones(n, dtype=torch.bool), torch.Generator().manual_seed(5))
    heading = torch.atan2(tm.vel[:, 1], tm.vel[:, 0])
    assert torch.allclose(tm.vel.norm(dim=-1), torch.full((n,), 0.03, dtype=F64))
    assert heading.min() >= math.radians(-60) - 1e-9 and heading.max() <= math.radians(60) + 1e-9
    assert heading.max() - heading.min() > math.radians(60)
    unit = tm.vel / tm.vel.norm(dim=-1, keepdim=True)
    for k in range(1, steps + 1):
        tm.step(dt, None)
        dist = tm.pos.norm(dim=-1)
        assert torch.allclose(dist, torch.full((n,), 0.03 * k * dt, dtype=F64), atol=1e-12)
        # Straight line through the origin along the drawn direction.
        cross = unit[:, 0] * tm.pos[:, 1] - unit[:, 1] * tm.pos[:, 0]
        assert cross.abs().max() < 1e-12
    # A fixed direction: due east (+y) at 0.05 m/s.
    east = TargetMotion(TargetConfig(kind="line", speed=0.05, direction_min_deg=90.0,
                                     direction_max_deg=90.0), 2, dtype=F64)
    east.reset(torch.ones(2, dtype=torch.bool), None)
    for _ in range(40):
        east.step(0.25, None)
    assert torch.allclose(east.pos, torch.tensor([[0.0, 0.5]] * 2, dtype=F64), atol=1e-12)


def test_random_walk_speed_never_exceeds_max_speed():
    # A strong diffusion and an initial speed at the cap, so that the cap really binds.
    cfg = TargetConfig(kind="random_walk", speed=0.08, walk_std=0.2, walk_tau=5.0, max_speed=0.08)
    n, dt = 256, 0.25
    tm = TargetMotion(cfg, n, dtype=F64)
    g = torch.Generator().manual_seed(6)
    tm.reset(torch.ones(n, dtype=torch.bool), g)
    capped = 0
    for _ in range(400):
        before = tm.pos.clone()
        tm.step(dt, g)
        speed = tm.vel.norm(dim=-1)
        assert (speed <= cfg.max_speed * (1 + 1e-9)).all()
        assert ((tm.pos - before).norm(dim=-1) <= cfg.max_speed * dt * (1 + 1e-9)).all()
        capped += int((speed > 0.999 * cfg.max_speed).sum())
    assert capped > 0
    assert tm.pos.norm(dim=-1).max() > 0.5  # it does wander off


def test_target_reset_only_touches_masked_targets():
    tm = TargetMotion(TargetConfig(kind="line", speed=0.05), 6, dtype=F64)
    tm.reset(torch.ones(6, dtype=torch.bool), torch.Generator().manual_seed(0))
    for _ in range(10):
        tm.step(0.25, None)
    pos, vel = tm.pos.clone(), tm.vel.clone()
    mask = torch.tensor([True, False, True, False, False, True])
    tm.reset(mask, torch.Generator().manual_seed(1))
    assert torch.equal(tm.pos[mask], torch.zeros(3, 2, dtype=F64))
    assert torch.equal(tm.pos[~mask], pos[~mask]) and torch.equal(tm.vel[~mask], vel[~mask])


# --- camera -------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("x", "y", "seen"), [
    (0.4, 0.0, True),  # the workspace centre P_c
    (0.1, 0.0, True),  # exactly min_range (inclusive)
    (0.099, 0.0, False),  # too close for the stereo pair
    (1.5, 0.0, True),  # exactly max_range (inclusive)
    (1.501, 0.0, False),  # too far
    (-0.4, 0.0, False),  # behind
    (0.0, 0.0, False),  # at the camera
    (0.0, 0.5, False),  # abeam to starboard
    (0.5 * math.cos(math.radians(49.9)), 0.5 * math.sin(math.radians(49.9)), True),
    (0.5 * math.cos(math.radians(50.1)), 0.5 * math.sin(math.radians(50.1)), False),
    (0.5 * math.cos(math.radians(49.9)), -0.5 * math.sin(math.radians(49.9)), True),
    (0.5 * math.cos(math.radians(50.1)), -0.5 * math.sin(math.radians(50.1)), False),
    (1.49 * math.cos(math.radians(49.9)), 1.49 * math.sin(math.radians(49.9)), True),  # far corner
    (0.11 * math.cos(math.radians(-49.9)), 0.11 * math.sin(math.radians(-49.9)), True),  # near corner
])
def test_camera_in_view_hand_cases(x, y, seen):
    cam = CameraConfig()
    assert cam.min_range == 0.1 and cam.max_range == 1.5 and cam.half_angle_deg == 50.0
    for dtype in (torch.float32, F64):
        assert bool(in_view(torch.tensor([x, y], dtype=dtype), cam)) is seen


def test_camera_wide_half_angle_sees_behind():
    cam = CameraConfig(min_range=0.0, max_range=2.0, half_angle_deg=180.0)
    pts = torch.tensor([[-1.0, 0.0], [0.0, -1.0], [0.0, 0.0], [1.0, 1.0], [3.0, 0.0]])
    assert in_view(pts, cam).tolist() == [True, True, True, True, False]


def test_paper_starts_facing_the_target_see_it():
    # The paper's starts (300, +-200) and (800, +-200) mm with the default heading pi.
    starts = torch.tensor([[0.3, 0.2], [0.3, -0.2], [0.8, 0.2], [0.8, -0.2]], dtype=F64)
    facing = torch.cat((starts, torch.full((4, 1), math.pi, dtype=F64)), -1)
    sim = make_sim(4, pose=facing)
    tb = sim.target_body()
    assert torch.allclose(tb[:, 0], starts[:, 0])  # ahead
    assert torch.allclose(tb[:, 1], starts[:, 1])  # heading pi flips both axes
    assert sim.target_in_view().all()
    away = make_sim(4, pose=torch.cat((starts, torch.zeros(4, 1, dtype=F64)), -1))
    assert not away.target_in_view().any()
    # Sign convention: heading north at the origin, a target due east is to starboard (+y, +90 deg).
    sim = make_sim(1)
    sim.target.pos = torch.tensor([[0.0, 0.5]], dtype=F64)
    xb, yb, bearing = sim.target_body()[0].tolist()
    assert xb == pytest.approx(0.0, abs=1e-12) and yb == pytest.approx(0.5)
    assert bearing == pytest.approx(math.pi / 2)


# --- bad input ----------------------------------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "field"), [
    ({"physics_dt": 0.0}, "physics_dt"),
    ({"physics_dt": -0.05}, "physics_dt"),
    ({"physics_dt": float("nan")}, "physics_dt"),
    ({"control_dt": 0.0}, "control_dt"),
    ({"control_dt": -0.25}, "control_dt"),
    ({"control_dt": 0.01}, "control_dt"),  # shorter than physics_dt
    ({"control_dt": 0.26}, "control_dt"),  # not a multiple of physics_dt
    ({"vehicle": VehicleParams(mass=0.0)}, "mass"),
    ({"vehicle": VehicleParams(mass=-8.0)}, "mass"),
])
def test_sim_config_validation_names_the_field(kwargs, field):
    """Checked once, where the env is built from config (the simulator trusts its config)."""
    cfg = SimConfig(**kwargs)
    with pytest.raises(ConfigError, match=rf"^sim\.\S*{field}=.* is not allowed: sim\.\S*{field} must be"):
        cfg.validate()
    with pytest.raises(ConfigError, match=rf"^sim\.\S*{field}="):
        buv.make_env(4, sim=cfg)


@pytest.mark.parametrize("num_envs", [0, -3])
def test_simulator_rejects_non_positive_num_envs(num_envs):
    with pytest.raises(ValueError, match="num_envs"):
        BUVSimulator(SimConfig(), TargetConfig(), num_envs)


def test_random_walk_start_speed_above_the_cap_is_rejected():
    with pytest.raises(ValueError, match=r"task\.target\.speed"):
        TargetConfig(kind="random_walk", speed=0.12, max_speed=0.08).validate()
