"""The behaviour policy of Algorithm 1: actor -> exploration noise (eq. 20) -> PID -> mixer (eq. 18).

``behaviour`` composes it; ``exploration`` (eq. 20) and ``supervision`` (eq. 18) hold the parts.
"""

from buv.policy.behaviour import Schedules, make_exploration_policy
from buv.policy.exploration import (
    NOISE_KINDS,
    SCHEDULE_UNITS,
    DecayingGaussianNoise,
    ExplorationConfig,
    ScheduleCounter,
    exploring,
)
from buv.policy.supervision import SupervisionConfig, SupervisionMixer

__all__ = [
    "NOISE_KINDS", "SCHEDULE_UNITS", "DecayingGaussianNoise", "ExplorationConfig", "Schedules",
    "ScheduleCounter", "SupervisionConfig", "SupervisionMixer", "exploring",
    "make_exploration_policy",
]
