"""The learning algorithms: a registry of actor-critic algorithms over TorchRL's losses
(``registry``: one module per algorithm), the contract each fills (``base``), the gradient step
they share (``Learner``) and eq. 19's periodic target updates (``target_update``)."""

from buv.algorithms.base import (
    LOSS_FUNCTIONS,
    AlgoConfig,
    Algorithm,
    EntropyConfig,
    LossTerms,
    OptimizerGroup,
)
from buv.algorithms.learner import Learner
from buv.algorithms.registry import ALGORITHMS, DEFAULT, get_algorithm
from buv.algorithms.target_update import (
    TARGET_UPDATE_KINDS,
    PeriodicSoftUpdate,
    TargetUpdateConfig,
    make_target_updater,
)

__all__ = [
    "ALGORITHMS", "DEFAULT", "LOSS_FUNCTIONS", "TARGET_UPDATE_KINDS", "AlgoConfig", "Algorithm",
    "EntropyConfig", "Learner", "LossTerms", "OptimizerGroup", "PeriodicSoftUpdate",
    "TargetUpdateConfig", "get_algorithm", "make_target_updater",
]
