"""The behaviour policy of Algorithm 1: actor -> exploration noise (eq. 20) -> PID -> mixer (eq. 18).

``behaviour`` composes it; ``exploration`` (eq. 20) and ``supervision`` (eq. 18) hold the parts,
``config`` their part of the training schema.
"""

from buv.lazy import lazy_names
from buv.policy.config import NOISE_KINDS, SCHEDULE_UNITS, ExplorationConfig, SupervisionConfig

_LAZY = {"Schedules": "buv.policy.behaviour", "make_exploration_policy": "buv.policy.behaviour",
         "DecayingGaussianNoise": "buv.policy.exploration",
         "ScheduleCounter": "buv.policy.exploration", "exploring": "buv.policy.exploration",
         "SupervisionMixer": "buv.policy.supervision"}


# the modules pull in torch and TorchRL: imported on first use, so that the schema
# (buv.config) reads the configs without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = [
    "NOISE_KINDS", "SCHEDULE_UNITS", "DecayingGaussianNoise", "ExplorationConfig", "Schedules",
    "ScheduleCounter", "SupervisionConfig", "SupervisionMixer", "exploring",
    "make_exploration_policy",
]
