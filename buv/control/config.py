"""The PID supervisor's part of the training schema (``PIDConfig``, eq. 17's gains and weights),
apart from the controller so that ``buv.config`` is built without torch."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from buv.validation import check, join, number

GAIN_NAMES = ("p_r", "i_r", "d_r", "p_x", "i_x", "d_x")
WEIGHT_NAMES = ("rho_r1", "rho_r2", "rho_x1", "rho_x2")


@dataclass
class PIDConfig:
    """Gains and weights of the PID supervisor (eq. 17).

    Errors: ``dpsi`` in rad (the target's bearing), ``dx`` in m (``x_o - x_c``); outputs are fin
    frequencies (dimensionless, in [-1, 1] after clipping). Defaults: the grid-search winner of
    ``python -m buv.experiments.tune_pid`` on the default plant (see docs/model.md, "PID supervisor tuning").

    Gains, weights and integral limits must be finite (the limits may be ``inf`` = no clamp) and
    non-negative: the sign convention is fixed by the controller (positive gains steer towards the
    target), so a negative gain is positive feedback and always a configuration error.
    """

    p_r: float = 5.04  # P_r [1/rad]: yaw proportional gain on dpsi
    i_r: float = 0.04  # I_r [1/(rad s)]: yaw integral gain on int dpsi dt
    d_r: float = 9.6  # D_r [s/rad]: yaw derivative gain on d(dpsi)/dt
    p_x: float = 21.6  # P_x [1/m]: surge proportional gain on dx
    i_x: float = 0.2  # I_x [1/(m s)]: surge integral gain on int dx dt
    d_x: float = 44.4  # D_x [s/m]: surge derivative gain on d(dx)/dt
    rho_r1: float = 1.0  # rho_r1 [-]: weight of the yaw component in the left fin f1
    rho_r2: float = 1.0  # rho_r2 [-]: weight of the yaw component in the right fin f2
    rho_x1: float = 1.0  # rho_x1 [-]: weight of the surge component in the left fin f1
    rho_x2: float = 1.0  # rho_x2 [-]: weight of the surge component in the right fin f2
    int_limit_r: float = 1.0  # [rad s]: anti-windup clamp, |int dpsi dt| <= int_limit_r
    int_limit_x: float = 0.5  # [m s]: anti-windup clamp, |int dx dt| <= int_limit_x
    d_filter: float = 0.0  # tau [s]: first-order low-pass on both derivative terms (0: no filter)

    def validate(self, prefix: str = "pid") -> None:
        for name in GAIN_NAMES + WEIGHT_NAMES:
            number(join(prefix, name), getattr(self, name), lo=0,
                   unit="(the controller fixes the sign convention; a negative value is "
                   "positive feedback)")
        for name in ("int_limit_r", "int_limit_x"):
            v = getattr(self, name)
            check(join(prefix, name), v, isinstance(v, (int, float)) and not isinstance(v, bool)
                  and not math.isnan(v) and v > 0, "a number > 0 (inf disables the anti-windup "
                  "clamp)")
        number(join(prefix, "d_filter"), self.d_filter, lo=0,
               unit="[s] (the derivative filter's time constant; 0: no filter)")

    def gains(self) -> list[float]:
        """[P_r, I_r, D_r, P_x, I_x, D_x]."""
        return [float(getattr(self, n)) for n in GAIN_NAMES]

    def to_dict(self) -> dict:
        return asdict(self)


__all__ = ["GAIN_NAMES", "WEIGHT_NAMES", "PIDConfig"]
