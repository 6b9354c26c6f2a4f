"""Plant parameters of the two-fin BUV (SI units inside the model).

The paper publishes no plant model; these defaults are the sourced estimates of
``shared/model-parameters.md`` (Fossen 3-DOF maneuvering form). ``docs/model.md`` gives each
value's basis and what the simulator measures with it. ``conf/sim/default.yaml`` mirrors these
defaults for Hydra; a test keeps the two equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields


def _require(cond: bool, name: str, value, allowed: str) -> None:
    if not cond:
        raise ValueError(f"{name}={value!r} is not allowed: {name} must be {allowed}")


@dataclass
class VehicleParams:
    """Rigid-body, added-mass, damping and fin coefficients (Fossen's symbols)."""

    mass: float = 8.0  # m [kg], neutrally buoyant ~8 L hull
    inertia_z: float = 0.20  # I_z [kg m^2], radius of gyration ~0.26 L
    x_udot: float = -0.64  # X_udot [kg], surge added mass (Lamb k1 = 0.082)
    y_vdot: float = -6.9  # Y_vdot [kg], sway added mass (Lamb k2 = 0.86)
    n_rdot: float = -0.10  # N_rdot [kg m^2], yaw added inertia
    x_u: float = -1.0  # X_u [N s/m], linear surge damping
    y_v: float = -4.0  # Y_v [N s/m], linear sway damping
    n_r: float = -0.02  # N_r [N m s], linear yaw damping
    x_uu: float = -12.0  # X_|u|u [kg/m], quadratic surge damping (1/2 rho C_D A)
    y_vv: float = -40.0  # Y_|v|v [kg/m], quadratic sway (cross-flow) damping
    n_rr: float = -0.30  # N_|r|r [N m s^2], quadratic yaw damping (strip theory)
    fin_offset: float = 0.13  # d [m], lateral distance of each fin's thrust line from the axis
    k_f: float = 0.20  # K_f [N], thrust of one fin at |f| = 1: T = K_f f |f|
    k_a: float = 0.0  # K_a [N s/m], optional inflow loss: T -= K_a |f| u
    fin_lag: float = 0.5  # T_f [s], first-order time constant of the fin frequency

    def validate(self) -> None:
        for name in ("mass", "inertia_z", "fin_offset", "k_f", "fin_lag"):
            v = getattr(self, name)
            _require(math.isfinite(v) and v > 0, f"sim.vehicle.{name}", v, "a finite number > 0")
        for name in ("x_udot", "y_vdot", "n_rdot", "x_u", "y_v", "n_r", "x_uu", "y_vv", "n_rr"):
            v = getattr(self, name)
            _require(math.isfinite(v) and v <= 0, f"sim.vehicle.{name}", v,
                     "a finite number <= 0 (Fossen sign convention: added mass and damping "
                     "derivatives are negative)")
        _require(math.isfinite(self.k_a) and self.k_a >= 0, "sim.vehicle.k_a", self.k_a,
                 "a finite number >= 0")

    def names(self) -> list[str]:
        return [f.name for f in fields(self)]


@dataclass
class RandomizationConfig:
    """Per-episode domain randomisation (for sim-to-real); relative spreads are uniform +-."""

    enabled: bool = False  # draw new plant parameters for each vehicle at every reset
    k_f: float = 0.3  # relative spread of K_f
    damping: float = 0.3  # relative spread of all linear and quadratic damping terms
    added_mass: float = 0.2  # relative spread of X_udot, Y_vdot, N_rdot
    fin_lag_min: float = 0.3  # [s] lower bound of the fin time constant
    fin_lag_max: float = 0.8  # [s] upper bound of the fin time constant
    fin_mismatch: float = 0.1  # relative left/right thrust mismatch (each fin independently)

    def validate(self) -> None:
        for name in ("k_f", "damping", "added_mass", "fin_mismatch"):
            v = getattr(self, name)
            _require(0 <= v < 1, f"sim.randomization.{name}", v, "in [0, 1)")
        _require(0 < self.fin_lag_min <= self.fin_lag_max, "sim.randomization.fin_lag_min", self.fin_lag_min,
                 f"> 0 and <= fin_lag_max={self.fin_lag_max}")


@dataclass
class CameraConfig:
    """The stereo camera's view in the plane: a wedge ahead of the vehicle (Fig. 3)."""

    min_range: float = 0.1  # [m] nearest distance the stereo pair can range
    max_range: float = 1.5  # [m] farthest distance
    half_angle_deg: float = 50.0  # [deg] half of the horizontal field of view

    def validate(self) -> None:
        _require(self.min_range >= 0, "sim.camera.min_range", self.min_range, ">= 0")
        _require(self.max_range > self.min_range, "sim.camera.max_range", self.max_range,
                 f"> min_range={self.min_range}")
        _require(0 < self.half_angle_deg <= 180, "sim.camera.half_angle_deg", self.half_angle_deg,
                 "in (0, 180]")


@dataclass
class SimConfig:
    """Everything the simulator needs; it knows nothing of rewards or learning."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    physics_dt: float = 0.05  # [s] RK4 integration step
    control_dt: float = 0.25  # [s] control period: one env step; a multiple of physics_dt
    compile: bool = False  # torch.compile the batched physics step (faster at large N, slow start)

    @property
    def substeps(self) -> int:
        return max(1, round(self.control_dt / self.physics_dt))

    def validate(self) -> None:
        self.vehicle.validate()
        self.randomization.validate()
        self.camera.validate()
        _require(math.isfinite(self.physics_dt) and self.physics_dt > 0, "sim.physics_dt",
                 self.physics_dt, "a finite number > 0 [s]")
        _require(math.isfinite(self.control_dt) and self.control_dt > 0, "sim.control_dt",
                 self.control_dt, "a finite number > 0 [s]")
        _require(self.control_dt >= self.physics_dt, "sim.control_dt", self.control_dt,
                 f">= physics_dt={self.physics_dt}")
        ratio = self.control_dt / self.physics_dt
        _require(abs(ratio - round(ratio)) < 1e-6, "sim.control_dt", self.control_dt,
                 f"an integer multiple of physics_dt={self.physics_dt}")
