"""DDPG, TD3 and SAC over TorchRL's losses, with eq. 19's periodic target updates."""

from buv.algorithms.config import (
    ALGORITHMS,
    LOSS_FUNCTIONS,
    TARGET_UPDATE_KINDS,
    AlgoConfig,
    TargetUpdateConfig,
)
from buv.algorithms.learner import Learner
from buv.algorithms.losses import LOSSES, LossTerms, make_loss
from buv.algorithms.target_update import PeriodicSoftUpdate, make_target_updater

__all__ = [
    "ALGORITHMS", "LOSSES", "LOSS_FUNCTIONS", "TARGET_UPDATE_KINDS", "AlgoConfig", "Learner",
    "LossTerms", "PeriodicSoftUpdate", "TargetUpdateConfig", "make_loss", "make_target_updater",
]
