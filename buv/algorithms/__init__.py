"""The learning algorithms: a registry of actor-critic algorithms over TorchRL's losses
(``registry``: one module per algorithm), the contract each fills (``base``), their config
(``config``), the gradient step they share (``Learner``) and eq. 19's periodic target updates
(``target_update``)."""

from buv.algorithms.base import Algorithm, LossTerms, OptimizerGroup
from buv.algorithms.config import (
    LOSS_FUNCTIONS,
    TARGET_UPDATE_KINDS,
    AlgoConfig,
    EntropyConfig,
    TargetUpdateConfig,
)
from buv.algorithms.registry import ALGORITHMS, DEFAULT, get_algorithm
from buv.lazy import lazy_names

_LAZY = {"Learner": "buv.algorithms.learner", "PeriodicSoftUpdate": "buv.algorithms.target_update",
         "make_target_updater": "buv.algorithms.target_update"}


# each pulls in torch and TorchRL: imported on first use, so that the schema (buv.config)
# reads the registry and the configs without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = [
    "ALGORITHMS", "DEFAULT", "LOSS_FUNCTIONS", "TARGET_UPDATE_KINDS", "AlgoConfig", "Algorithm",
    "EntropyConfig", "Learner", "LossTerms", "OptimizerGroup", "PeriodicSoftUpdate",
    "TargetUpdateConfig", "get_algorithm", "make_target_updater",
]
