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


def fin_thrust(f: torch.Tensor, k_f: torch.Tensor, k_a: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Thrust of one fin [N]: ``T = K_f f |f| - K_a |f| u``, sign-preserving and saturating with |f| <= 1."""
    af = f.abs()
    return k_f * f * af - k_a * af * u


def derivative(s: torch.Tensor, cmd: torch.Tensor, wrench: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """Time derivative of the state ``s`` [8, N] under fin commands ``cmd`` [2, N] and an
    external body-frame wrench ``wrench`` [3, N] (force X, Y in N, moment N in N m)."""
    psi, u, v, r, f1, f2 = s[PSI], s[U], s[V], s[R], s[F1], s[F2]
    t1 = fin_thrust(f1, c[C["kf1"]], c[C["ka"]], u)
    t2 = fin_thrust(f2, c[C["kf2"]], c[C["ka"]], u)
    m11, m22 = c[C["m11"]], c[C["m22"]]
    # tau + tau_ext - C(nu) nu - D(nu) nu, then M^-1 (M is diagonal).
    fx = t1 + t2 + wrench[0] + m22 * v * r - (c[C["du"]] + c[C["duu"]] * u.abs()) * u
    fy = wrench[1] - m11 * u * r - (c[C["dv"]] + c[C["dvv"]] * v.abs()) * v
    mz = (c[C["d"]] * (t1 - t2) + wrench[2] - (m22 - m11) * u * v
          - (c[C["dr"]] + c[C["drr"]] * r.abs()) * r)
    cos, sin = torch.cos(psi), torch.sin(psi)
    inv_lag = c[C["inv_lag"]]
    return torch.stack((
        u * cos - v * sin,
        u * sin + v * cos,
        r,
        fx * c[C["inv_m11"]],
        fy * c[C["inv_m22"]],
        mz * c[C["inv_m33"]],
        (cmd[0] - f1) * inv_lag,
        (cmd[1] - f2) * inv_lag,
    ))


def rk4_step(s: torch.Tensor, cmd: torch.Tensor, wrench: torch.Tensor, c: torch.Tensor,
             dt: float, substeps: int) -> torch.Tensor:
    """Advance ``s`` by ``substeps`` classical RK4 steps of ``dt`` with the inputs held
    (zero-order hold over one control period); the heading is wrapped to [-pi, pi)."""
    half = 0.5 * dt
    sixth = dt / 6.0
    for _ in range(substeps):
        k1 = derivative(s, cmd, wrench, c)
        k2 = derivative(s + half * k1, cmd, wrench, c)
        k3 = derivative(s + half * k2, cmd, wrench, c)
        k4 = derivative(s + dt * k3, cmd, wrench, c)
        s = s + sixth * (k1 + 2.0 * (k2 + k3) + k4)
    psi = torch.remainder(s[PSI] + torch.pi, 2 * torch.pi) - torch.pi
    return torch.cat((s[:PSI], psi[None], s[PSI + 1:]))
