"""The behaviour policy's part of the training schema: eq. 20's exploration noise
(``ExplorationConfig``) and eq. 18's supervision (``SupervisionConfig``), apart from the modules so
that ``buv.config`` is built without torch."""

from __future__ import annotations

from dataclasses import dataclass

from buv.validation import choice, join, number

NOISE_KINDS = ("decay", "none")  # eq. 20's decaying Gaussian, or no added noise
SCHEDULE_UNITS = ("frames", "steps", "episodes")  # what the schedules' t counts (ScheduleCounter.advance)


@dataclass
class ExplorationConfig:
    """Eq. 20's exploration noise (Hydra: ``exploration.*``)."""

    kind: str = "decay"  # one of NOISE_KINDS; "none" = no added noise (Table I method 5)
    c0: float = 0.3  # c_0, eq. 20: initial noise std [action units, fins in [-1, 1]]
    decay: float = 0.99999  # eq. 20's 0.999: factor per unit of t (0.3 -> 0.1 in ~110k frames)
    floor: float = 0.1  # eq. 20's 0.01: lower bound on c_t [action units]
    unit: str = "frames"  # what t counts: "frames" (vehicle steps), "steps" or "episodes"

    def validate(self, prefix: str = "exploration") -> None:
        choice(join(prefix, "kind"), self.kind, NOISE_KINDS)
        for name in ("c0", "floor"):
            number(join(prefix, name), getattr(self, name), lo=0, unit="[action units]")
        number(join(prefix, "decay"), self.decay, 0, 1, lo_open=True)
        choice(join(prefix, "unit"), self.unit, SCHEDULE_UNITS)


@dataclass
class SupervisionConfig:
    """Eq. 18's PID supervision (Hydra: ``supervision.*``)."""

    enabled: bool = True  # Table I "actor network supervised training"; False: never the PID
    pro0: float = 1.0  # PRO_0, eq. 18: initial probability of executing the PID's action
    decay: float = 0.99997  # eq. 18's 0.999: factor per unit of t (half-life ~23k frames)
    floor: float = 0.01  # eq. 18: PRO_r = max(rand, floor); supervision ends once PRO_t < floor
    unit: str = "frames"  # what t counts: "frames" (vehicle steps), "steps" (eq. 18's training
    #                       steps: num_envs frames each) or "episodes"
    aux_weight: float = 0.0  # ours, not the paper's: weight of ||pi(s) - a_pid||^2 (0 = off)

    def validate(self, prefix: str = "supervision") -> None:
        for name in ("pro0", "floor"):
            number(join(prefix, name), getattr(self, name), 0, 1, unit="(a probability)")
        number(join(prefix, "decay"), self.decay, 0, 1, lo_open=True)
        choice(join(prefix, "unit"), self.unit, SCHEDULE_UNITS)
        number(join(prefix, "aux_weight"), self.aux_weight, lo=0)


__all__ = ["NOISE_KINDS", "SCHEDULE_UNITS", "ExplorationConfig", "SupervisionConfig"]
