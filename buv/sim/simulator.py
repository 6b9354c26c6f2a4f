"""The batched BUV simulator: N vehicles and their targets advanced together in torch.

It knows nothing of rewards or learning: it integrates the plant (``dynamics``), moves the targets
(``target``) and reports what the camera sees (``camera``).
"""

from __future__ import annotations

import numbers

import torch

from buv.sim import dynamics
from buv.sim.camera import in_view_polar
from buv.sim.dynamics import COEF, F1, F2, PSI, C, R, U, X, Y
from buv.sim.frames import world_to_body
from buv.sim.params import SimConfig
from buv.sim.target import TargetConfig, TargetMotion


def target_body(state: torch.Tensor, target_pos: torch.Tensor) -> torch.Tensor:
    """[N, 3]: targets at world ``target_pos`` [N, 2] seen from vehicles in ``state`` [8, N]:
    x_o, y_o [m] in the body frame and the bearing atan2(y_o, x_o) [rad]."""
    xb, yb = world_to_body(target_pos[:, 0] - state[X], target_pos[:, 1] - state[Y], state[PSI])
    return torch.stack((xb, yb, torch.atan2(yb, xb)), -1)


class BUVSimulator:
    """State of N vehicles (rows of ``dynamics``) and N targets, stepped one control period at a time."""

    def __init__(self, cfg: SimConfig, target: TargetConfig, num_envs: int,
                 device: torch.device | str = "cpu", dtype=torch.float32):
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral) or num_envs <= 0:
            raise ValueError(f"num_envs={num_envs!r} is not allowed: num_envs must be an int >= 1")
        self.cfg = cfg
        self.num_envs = num_envs = int(num_envs)
        self.device = torch.device(device)
        self.dtype = dtype
        self.state = torch.zeros(dynamics.STATE_DIM, num_envs, device=self.device, dtype=dtype)
        self.nominal = dynamics.coefficients(cfg.vehicle, num_envs, self.device, dtype)
        self.coef = self.nominal.clone()
        self.target = TargetMotion(target, num_envs, self.device, dtype)
        self._zero_wrench = torch.zeros(3, num_envs, device=self.device, dtype=dtype)
        # K_a is never randomised, so a zero K_a lets the step skip the inflow-loss terms.
        self._inflow_loss = cfg.vehicle.k_a != 0.0
        self._step_fn = dynamics.rk4_step
        if cfg.compile:
            self._step_fn = torch.compile(dynamics.rk4_step, dynamic=False, fullgraph=True)

    # --- views (world frame, SI) ----------------------------------------------------------
    @property
    def pose(self) -> torch.Tensor:
        """[N, 3]: x, y [m], psi [rad]."""
        return self.state[X:PSI + 1].T

    @property
    def velocity(self) -> torch.Tensor:
        """[N, 3]: u, v [m/s], r [rad/s] (body frame)."""
        return self.state[U:R + 1].T

    @property
    def fins(self) -> torch.Tensor:
        """[N, 2]: the fins' actual frequencies after the lag."""
        return self.state[F1:F2 + 1].T

    def target_body(self) -> torch.Tensor:
        """[N, 3]: the target in the body frame: x_o, y_o [m] and its bearing atan2(y_o, x_o) [rad]."""
        return target_body(self.state, self.target.pos)

    def target_in_view(self, target_body: torch.Tensor | None = None) -> torch.Tensor:
        """[N] bool: the camera sees the target (``target_body`` as returned by ``target_body()``)."""
        tb = self.target_body() if target_body is None else target_body
        return in_view_polar(torch.hypot(tb[:, 0], tb[:, 1]), tb[:, 2], self.cfg.camera)

    # --- dynamics ---------------------------------------------------------------------------
    def reset(self, mask: torch.Tensor, pose: torch.Tensor, generator: torch.Generator | None = None) -> None:
        """Place the masked vehicles at ``pose`` [N, 3] at rest with fins off, their targets at the
        origin; redraw their plant parameters when randomisation is on."""
        state = torch.zeros_like(self.state)
        state[X:PSI + 1] = pose.T.to(self.dtype)
        self.state = torch.where(mask[None], state, self.state)
        if self.cfg.randomization.enabled:
            self.coef = torch.where(mask[None], self._randomized(generator), self.coef)
        self.target.reset(mask, generator)

    def _randomized(self, g: torch.Generator | None) -> torch.Tensor:
        rc = self.cfg.randomization
        n = self.num_envs

        def spread(rel: float) -> torch.Tensor:
            return 1.0 + rel * (2 * torch.rand(n, generator=g, device=self.device, dtype=self.dtype) - 1)

        c = self.nominal.clone()
        kf = spread(rc.k_f)
        c[C["kf1"]] *= kf * spread(rc.fin_mismatch)
        c[C["kf2"]] *= kf * spread(rc.fin_mismatch)
        damp = spread(rc.damping)
        for name in ("du", "duu", "dv", "dvv", "dr", "drr"):
            c[C[name]] *= damp
        am = spread(rc.added_mass)
        v = self.cfg.vehicle
        m11 = v.mass - v.x_udot * am
        m22 = v.mass - v.y_vdot * am
        m33 = v.inertia_z - v.n_rdot * am
        c[C["m11"]], c[C["m22"]] = m11, m22
        c[C["inv_m11"]], c[C["inv_m22"]], c[C["inv_m33"]] = 1 / m11, 1 / m22, 1 / m33
        lag = rc.fin_lag_min + (rc.fin_lag_max - rc.fin_lag_min) * torch.rand(
            n, generator=g, device=self.device, dtype=self.dtype)
        c[C["inv_lag"]] = 1.0 / lag
        return c

    def step(self, fin_cmd: torch.Tensor, wrench: torch.Tensor | None = None,
             generator: torch.Generator | None = None) -> None:
        """Advance one control period with fin commands ``fin_cmd`` [N, 2] in [-1, 1] and an optional
        external body-frame wrench [N, 3] (N, N, N m) held over the period."""
        w = self._zero_wrench if wrench is None else wrench.T.to(self.dtype)
        self.state = self._step_fn(self.state, fin_cmd.T.to(self.dtype), w, self.coef,
                                   self.cfg.physics_dt, self.cfg.substeps, self._inflow_loss)
        self.target.step(self.cfg.control_dt, generator)


__all__ = ["BUVSimulator", "COEF", "target_body"]
