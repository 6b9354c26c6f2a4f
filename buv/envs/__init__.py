"""TorchRL (and gymnasium) environments over the BUV simulator."""

from buv.envs.factory import EnvConfig, env_config, make_env, mdp_transforms
from buv.envs.task import PAPER_STARTS_MM, StartConfig, TaskConfig
from buv.envs.tracking import BUVTrackingEnv

__all__ = [
    "BUVTrackingEnv", "EnvConfig", "PAPER_STARTS_MM", "StartConfig", "TaskConfig",
    "env_config", "make_env", "mdp_transforms",
]
