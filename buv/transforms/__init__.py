"""TensorDict transforms that turn the raw BUV env into the paper's MDP. No algorithms in here."""

from buv.lazy import lazy_names
from buv.transforms.config import (
    ControlDisturbanceConfig,
    DisturbanceConfig,
    ObservationConfig,
    PushConfig,
    ResidualConfig,
    RewardConfig,
    ShapingConfig,
    StateDisturbanceConfig,
)

_LAZY = {"ControlDisturbance": "buv.transforms.disturbance",
         "RandomPush": "buv.transforms.disturbance",
         "StateDisturbance": "buv.transforms.disturbance",
         "TrackingMetrics": "buv.transforms.metrics", "TrackingReward": "buv.transforms.reward",
         "GompertzShaping": "buv.transforms.shaping", "gompertz": "buv.transforms.shaping",
         "round_half_away": "buv.transforms.shaping", "ResidualPID": "buv.transforms.residual", "TrackingState": "buv.transforms.state",
         "tracking_state": "buv.transforms.state"}


# the transforms pull in torch and TorchRL: imported on first use, so that the schema
# (buv.config) reads the configs without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = [
    "ControlDisturbance", "ControlDisturbanceConfig", "DisturbanceConfig", "GompertzShaping",
    "ObservationConfig", "PushConfig", "RandomPush", "ResidualConfig", "ResidualPID", "RewardConfig", "ShapingConfig",
    "StateDisturbance", "StateDisturbanceConfig", "TrackingMetrics", "TrackingReward",
    "TrackingState", "gompertz", "round_half_away", "tracking_state",
]
