"""TensorDict transforms that turn the raw BUV env into the paper's MDP. No algorithms in here."""

from buv.transforms.disturbance import (
    ControlDisturbance,
    ControlDisturbanceConfig,
    DisturbanceConfig,
    PushConfig,
    RandomPush,
    StateDisturbance,
    StateDisturbanceConfig,
)
from buv.transforms.metrics import TrackingMetrics
from buv.transforms.reward import RewardConfig, TrackingReward
from buv.transforms.shaping import GompertzShaping, ShapingConfig, gompertz, round_half_away
from buv.transforms.state import ObservationConfig, TrackingState, tracking_state

__all__ = [
    "ControlDisturbance", "ControlDisturbanceConfig", "DisturbanceConfig", "GompertzShaping",
    "ObservationConfig", "PushConfig", "RandomPush", "RewardConfig", "ShapingConfig",
    "StateDisturbance", "StateDisturbanceConfig", "TrackingMetrics", "TrackingReward",
    "TrackingState", "gompertz", "round_half_away", "tracking_state",
]
