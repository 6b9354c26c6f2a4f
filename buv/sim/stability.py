"""Whether classical RK4 at ``physics_dt`` is stable for a plant: checked before anything runs.

RK4 applied to ``x' = -lam x`` multiplies ``x`` by ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` per
step, ``z = -lam h``; it is stable while ``|R(z)| <= 1``, i.e. ``lam h <= 2.7853`` (the real root of
``R(z) = 1``). Beyond that the integrated state grows geometrically and reaches inf/NaN within
an episode. Linearising ``derivative`` in ``buv.sim.dynamics`` about a motion, the diagonal of its
Jacobian gives one such rate per state (the off-diagonal Coriolis terms are small at the
plant's speeds and are left out):

    fin lag    lam_f = 1 / T_f
    surge      lam_u = (d_u + 2 d_uu |u| + 2 K_a) / m11       (m11 = m - X_udot)
    sway       lam_v = (d_v + 2 d_vv |v|) / m22               (m22 = m - Y_vdot)
    yaw        lam_r = (d_r + 2 d_rr |r|) / m33               (m33 = I_z - N_rdot)

with ``d_* = -X_u, -X_|u|u, ...`` the damping magnitudes. The quadratic terms grow with speed, so
each rate is taken at the fastest steady motion the forces can drive, ``d s + d_q s^2 = F_max``:
surge under both fins at full thrust plus the largest push, sway under the push alone, yaw under
the fins' full differential moment plus the push moment. With randomisation on, each rate takes
the worst corner of the ranges (damping at its largest for the rate, at its smallest for the
speed; added mass at its smallest; thrust at its largest; ``fin_lag_min``).
"""

from __future__ import annotations

import math

from buv.validation import ConfigError, join

RK4_REAL_LIMIT = 2.7853  # |R(-x)| <= 1 for 0 <= x <= 2.7853 (classical RK4)


def _top_speed(lin: float, quad: float, force: float) -> float:
    """The steady speed at which damping ``lin s + quad s^2`` balances ``force`` (inf if none)."""
    if force <= 0:
        return 0.0
    if quad > 0:
        return (-lin + math.sqrt(lin * lin + 4 * quad * force)) / (2 * quad)
    return force / lin if lin > 0 else math.inf


def stiffest_rates(sim, push_force: float = 0.0, push_moment: float = 0.0) -> dict[str, float]:
    """The worst-case rate ``lam`` [1/s] of each state group (see the module docstring)."""
    v, rc = sim.vehicle, sim.randomization
    on = rc.enabled
    damp_hi, damp_lo = (1 + rc.damping, 1 - rc.damping) if on else (1.0, 1.0)
    am_lo = 1 - rc.added_mass if on else 1.0
    thrust_hi = (1 + rc.k_f) * (1 + rc.fin_mismatch) if on else 1.0
    kf = v.k_f * thrust_hi
    m11 = v.mass - v.x_udot * am_lo
    m22 = v.mass - v.y_vdot * am_lo
    m33 = v.inertia_z - v.n_rdot * am_lo
    du, duu, dv, dvv, dr, drr = (-v.x_u, -v.x_uu, -v.y_v, -v.y_vv, -v.n_r, -v.n_rr)
    u = _top_speed(du * damp_lo, duu * damp_lo, 2 * kf + push_force)
    sway = _top_speed(dv * damp_lo, dvv * damp_lo, push_force)
    r = _top_speed(dr * damp_lo, drr * damp_lo, 2 * v.fin_offset * kf + push_moment)
    return {
        "fin": 1.0 / (rc.fin_lag_min if on else v.fin_lag),
        "surge": (damp_hi * (du + 2 * duu * u) + 2 * v.k_a) / m11,
        "sway": damp_hi * (dv + 2 * dvv * sway) / m22,
        "yaw": damp_hi * (dr + 2 * drr * r) / m33,
    }


_CAUSES = {  # which config values set each damping rate, for the message
    "surge": ("vehicle.x_u", "vehicle.x_uu", "vehicle.k_a", "vehicle.k_f", "push.force"),
    "sway": ("vehicle.y_v", "vehicle.y_vv", "push.force"),
    "yaw": ("vehicle.n_r", "vehicle.n_rr", "vehicle.k_f", "push.moment"),
}


def check_rk4_stable(sim, prefix: str = "sim", push_force: float = 0.0,
                     push_moment: float = 0.0) -> None:
    """Raise ``ConfigError`` naming the values that make the plant too stiff for RK4 at
    ``physics_dt`` (the fin lag, or ``physics_dt`` and the damping/force values that set the
    rate), unless every rate satisfies ``lam * physics_dt <= 2.7853``."""
    h = sim.physics_dt
    rates = stiffest_rates(sim, push_force, push_moment)
    if not rates["fin"] * h <= RK4_REAL_LIMIT:
        name = "randomization.fin_lag_min" if sim.randomization.enabled else "vehicle.fin_lag"
        key, lag = join(prefix, name), 1.0 / rates["fin"]
        raise ConfigError(
            f"{key}={lag!r} is not allowed: {key} must be >= {h / RK4_REAL_LIMIT:.4g} [s] "
            f"(physics_dt / {RK4_REAL_LIMIT}) for RK4 at physics_dt={h} to stay stable; "
            "raise it or lower physics_dt")
    env = prefix.rsplit(".", 1)[0] + "." if "." in prefix else ""
    for name, lam in rates.items():
        if name != "fin" and not lam * h <= RK4_REAL_LIMIT:  # also catches inf/NaN
            causes = [join(prefix, c) if c.startswith("vehicle.") else f"{env}disturbance.{c}"
                      for c in _CAUSES[name]]
            key = join(prefix, "physics_dt")
            raise ConfigError(
                f"{key}={h!r} is not allowed: {key} must be <= {RK4_REAL_LIMIT / lam:.4g} [s] "
                f"for RK4 to stay stable on this plant: its {name} damping rate reaches "
                f"{lam:.4g} 1/s (rate * physics_dt = {lam * h:.3g} > {RK4_REAL_LIMIT}), set by "
                f"{', '.join(causes)}; lower physics_dt or make those values less extreme")
