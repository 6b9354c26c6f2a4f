"""Plant parameters of the two-fin BUV (SI units inside the model), and how the target moves
(``TargetConfig``, the settings of ``buv.sim.target.TargetMotion``): the simulator's configs, which
import no torch (``buv.config`` builds the training schema from them).

The paper publishes no plant model; these defaults are sourced estimates in Fossen's 3-DOF
maneuvering form. ``docs/model.md`` gives each value's basis and what the simulator measures with
it. ``buv/conf/sim/default.yaml`` mirrors these
defaults for Hydra; a test keeps the two equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from buv.validation import check, choice, join, number, positive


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

    def validate(self, prefix: str = "sim.vehicle") -> None:
        for name in ("mass", "inertia_z", "fin_offset", "k_f", "fin_lag"):
            positive(join(prefix, name), getattr(self, name))
        for name in ("x_udot", "y_vdot", "n_rdot", "x_u", "y_v", "n_r", "x_uu", "y_vv", "n_rr"):
            number(join(prefix, name), getattr(self, name), hi=0,
                   unit="(Fossen sign convention: added mass and damping derivatives are negative)")
        number(join(prefix, "k_a"), self.k_a, lo=0)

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

    def validate(self, prefix: str = "sim.randomization") -> None:
        for name in ("k_f", "damping", "added_mass", "fin_mismatch"):
            number(join(prefix, name), getattr(self, name), 0, 1, hi_open=True)
        positive(join(prefix, "fin_lag_max"), self.fin_lag_max, unit="[s]")
        number(join(prefix, "fin_lag_min"), self.fin_lag_min, 0, self.fin_lag_max, lo_open=True,
               unit="[s] (fin_lag_max bounds it)")


@dataclass
class CameraConfig:
    """The stereo camera's view in the plane: a wedge ahead of the vehicle (Fig. 3)."""

    min_range: float = 0.1  # [m] nearest distance the stereo pair can range
    max_range: float = 1.5  # [m] farthest distance
    half_angle_deg: float = 50.0  # [deg] half of the horizontal field of view

    def validate(self, prefix: str = "sim.camera") -> None:
        number(join(prefix, "min_range"), self.min_range, lo=0, unit="[m]")
        number(join(prefix, "max_range"), self.max_range, lo=self.min_range, lo_open=True,
               unit="[m] (min_range bounds it)")
        number(join(prefix, "half_angle_deg"), self.half_angle_deg, 0, 180, lo_open=True,
               unit="[deg]")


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

    def validate(self, prefix: str = "sim", push_force: float = 0.0,
                 push_moment: float = 0.0) -> None:
        """Each value, then whether RK4 at ``physics_dt`` is stable for this plant (with its
        randomisation ranges and pushes up to ``push_force`` [N] / ``push_moment`` [N m]; see
        ``buv.sim.stability``)."""
        from buv.sim.stability import check_rk4_stable

        self.vehicle.validate(join(prefix, "vehicle"))
        self.randomization.validate(join(prefix, "randomization"))
        self.camera.validate(join(prefix, "camera"))
        positive(join(prefix, "physics_dt"), self.physics_dt, unit="[s]")
        number(join(prefix, "control_dt"), self.control_dt, lo=self.physics_dt,
               unit=f"[s] (>= physics_dt={self.physics_dt})")
        ratio = self.control_dt / self.physics_dt
        check(join(prefix, "control_dt"), self.control_dt, abs(ratio - round(ratio)) < 1e-6,
              f"a whole multiple of physics_dt={self.physics_dt} (RK4 substeps per control step)")
        check_rk4_stable(self, prefix, push_force, push_moment)


MOTIONS = ("static", "line", "random_walk")  # the motions a target can have; codes 0, 1, 2
TARGET_KINDS = (*MOTIONS, "mixture")


@dataclass
class TargetConfig:
    """How the target moves; it always starts at the world origin (the paper's setting)."""

    kind: str = "static"  # static | line | random_walk | mixture (each episode draws one of the three)
    speed: float = 0.03  # [m/s] line: constant speed; random_walk: initial mean speed
    speed_min: float | None = None  # [m/s] if set, each episode's speed is uniform in [speed_min, speed]
    mixture: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])  # mixture: weights of static, line, random_walk
    direction_min_deg: float = -180.0  # [deg] line: heading of travel drawn uniformly in [min, max]
    direction_max_deg: float = 180.0  # [deg]
    walk_std: float = 0.02  # [m/s / sqrt(s)] random_walk: velocity diffusion (Ornstein-Uhlenbeck)
    walk_tau: float = 5.0  # [s] random_walk: velocity mean-reversion time
    max_speed: float = 0.08  # [m/s] random_walk: speed cap (the vehicle tops out near 0.15 m/s)

    def validate(self, prefix: str = "task.target") -> None:
        choice(join(prefix, "kind"), self.kind, TARGET_KINDS)
        positive(join(prefix, "max_speed"), self.max_speed, unit="[m/s]")
        walks = self.kind == "random_walk" or (self.kind == "mixture" and self.mixture[2:3] != [0])
        hi = self.max_speed if walks else None
        number(join(prefix, "speed"), self.speed, lo=0, hi=hi,
               unit="[m/s]" + (" (max_speed bounds a random walk)" if hi is not None else ""))
        if self.speed_min is not None:
            number(join(prefix, "speed_min"), self.speed_min, lo=0, hi=self.speed,
                   unit="[m/s] (speed bounds it), or null for a constant speed")
        check(join(prefix, "mixture"), self.mixture, len(self.mixture) == len(MOTIONS)
              and all(math.isfinite(w) and w >= 0 for w in self.mixture) and sum(self.mixture) > 0,
              "three finite weights >= 0, not all 0, for static, line, random_walk")
        number(join(prefix, "direction_max_deg"), self.direction_max_deg, unit="[deg]")
        number(join(prefix, "direction_min_deg"), self.direction_min_deg,
               hi=self.direction_max_deg, unit="[deg] (direction_max_deg bounds it)")
        number(join(prefix, "walk_std"), self.walk_std, lo=0)
        positive(join(prefix, "walk_tau"), self.walk_tau, unit="[s]")
