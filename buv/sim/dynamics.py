"""Planar 3-DOF maneuvering model of the two-fin BUV (Fossen), batched over vehicles.

    M nu_dot + C(nu) nu + D(nu) nu = tau + tau_ext,    nu = [u, v, r]
    eta_dot = R(psi) nu,                                eta = [x, y, psi]
    f_dot = (f_cmd - f) / T_f                           (first-order fin lag)

Frames follow Fossen's convention, seen from above: world x north, y east; body x forward,
y starboard (right); psi and r positive clockwise (to starboard). Fin 1 is the left (port) fin,
fin 2 the right (starboard) one, so a stronger left fin turns the vehicle right:
surge force X = T1 + T2, yaw moment N = d (T1 - T2).

State rows (struct-of-arrays, shape [8, N], so every row is contiguous):
    0 x [m], 1 y [m], 2 psi [rad], 3 u [m/s], 4 v [m/s], 5 r [rad/s], 6 f1, 7 f2 (fin frequency)
The plant coefficients are one [K, N] tensor (rows named in ``COEF``) so that each vehicle can
carry its own randomised parameters without any Python loop over vehicles.
"""

from __future__ import annotations

import torch

from buv.sim.frames import body_to_world, ssa
from buv.sim.params import VehicleParams

STATE_DIM = 8
X, Y, PSI, U, V, R, F1, F2 = range(STATE_DIM)

# Row names of the coefficient tensor. Damping magnitudes are stored positive.
COEF = (
    "m11", "m22", "inv_m11", "inv_m22", "inv_m33",
    "du", "duu", "dv", "dvv", "dr", "drr",
    "kf1", "kf2", "ka", "d", "inv_lag",
)
C = {name: i for i, name in enumerate(COEF)}


def coefficients(p: VehicleParams, n: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """Plant coefficients of ``p`` repeated for ``n`` vehicles, shape [K, n]."""
    m11 = p.mass - p.x_udot
    m22 = p.mass - p.y_vdot
    m33 = p.inertia_z - p.n_rdot
    values = {
        "m11": m11, "m22": m22, "inv_m11": 1.0 / m11, "inv_m22": 1.0 / m22, "inv_m33": 1.0 / m33,
        "du": -p.x_u, "duu": -p.x_uu, "dv": -p.y_v, "dvv": -p.y_vv, "dr": -p.n_r, "drr": -p.n_rr,
        "kf1": p.k_f, "kf2": p.k_f, "ka": p.k_a, "d": p.fin_offset, "inv_lag": 1.0 / p.fin_lag,
    }
    col = torch.tensor([values[k] for k in COEF], device=device, dtype=dtype)
    return col[:, None].expand(len(COEF), n).contiguous()


def fin_thrust(f: torch.Tensor, k_f: torch.Tensor, k_a: torch.Tensor | None,
               u: torch.Tensor) -> torch.Tensor:
    """Thrust of one fin [N]: ``T = K_f f |f| - K_a |f| u``, sign-preserving and saturating with
    |f| <= 1. ``k_a=None`` skips the inflow loss (the default plant has K_a = 0)."""
    af = f.abs()
    thrust = k_f * f * af
    return thrust if k_a is None else thrust - k_a * af * u


def derivative(s: torch.Tensor, cmd: tuple[torch.Tensor, torch.Tensor],
               wrench: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
               c: tuple[torch.Tensor, ...], inflow_loss: bool = True) -> torch.Tensor:
    """Time derivative of the state ``s`` [8, N] under fin commands ``cmd`` (2 rows [N]) and an
    external body-frame wrench (3 rows [N]: force X, Y in N, moment N in N m). ``c`` is the
    coefficient tensor unbound into rows (``COEF`` order), so no indexing happens per call."""
    (m11, m22, inv_m11, inv_m22, inv_m33, du, duu, dv, dvv, dr, drr,
     kf1, kf2, ka, d, inv_lag) = c
    _, _, psi, u, v, r, f1, f2 = s.unbind(0)
    t1 = fin_thrust(f1, kf1, ka if inflow_loss else None, u)
    t2 = fin_thrust(f2, kf2, ka if inflow_loss else None, u)
    # tau + tau_ext - C(nu) nu - D(nu) nu, then M^-1 (M is diagonal).
    fx = t1 + t2 + wrench[0] + m22 * v * r - (du + duu * u.abs()) * u
    fy = wrench[1] - m11 * u * r - (dv + dvv * v.abs()) * v
    mz = d * (t1 - t2) + wrench[2] - (m22 - m11) * u * v - (dr + drr * r.abs()) * r
    x_dot, y_dot = body_to_world(u, v, psi)  # eta_dot = R(psi) nu
    return torch.stack((
        x_dot,
        y_dot,
        r,
        fx * inv_m11,
        fy * inv_m22,
        mz * inv_m33,
        (cmd[0] - f1) * inv_lag,
        (cmd[1] - f2) * inv_lag,
    ))


def rk4_step(s: torch.Tensor, cmd: torch.Tensor, wrench: torch.Tensor, coef: torch.Tensor,
             dt: float, substeps: int, inflow_loss: bool = True) -> torch.Tensor:
    """Advance ``s`` [8, N] by ``substeps`` classical RK4 steps of ``dt`` with the fin commands
    ``cmd`` [2, N] and wrench [3, N] held (zero-order hold over one control period); the heading
    is wrapped to [-pi, pi)."""
    half = 0.5 * dt
    sixth = dt / 6.0
    c, u, w = coef.unbind(0), cmd.unbind(0), wrench.unbind(0)
    for _ in range(substeps):
        k1 = derivative(s, u, w, c, inflow_loss)
        k2 = derivative(torch.add(s, k1, alpha=half), u, w, c, inflow_loss)
        k3 = derivative(torch.add(s, k2, alpha=half), u, w, c, inflow_loss)
        k4 = derivative(torch.add(s, k3, alpha=dt), u, w, c, inflow_loss)
        # s + dt/6 (k1 + 2 k2 + 2 k3 + k4), in fused adds (fewer eager ops per substep)
        s = torch.add(s, torch.add(k1, k2 + k3, alpha=2.0) + k4, alpha=sixth)
    return torch.cat((s[:PSI], ssa(s[PSI])[None], s[PSI + 1:]))
