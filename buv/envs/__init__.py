"""TorchRL (and gymnasium) environments over the BUV simulator."""

from buv.envs.config import EnvConfig, controller_env, env_config
from buv.envs.task import PAPER_STARTS_MM, StartConfig, TaskConfig
from buv.lazy import lazy_names

_LAZY = {"make_env": "buv.envs.factory",
         "mdp_transforms": "buv.envs.factory", "BUVTrackingEnv": "buv.envs.tracking"}


# the envs pull in torch and TorchRL: imported on first use, so that the schema
# (buv.config) reads the configs without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = [
    "BUVTrackingEnv", "EnvConfig", "PAPER_STARTS_MM", "StartConfig", "TaskConfig",
    "controller_env", "env_config", "make_env", "mdp_transforms",
]
