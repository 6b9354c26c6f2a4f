"""TorchRL (and gymnasium) environments over the BUV simulator."""

from buv.envs.config import EnvConfig
from buv.envs.task import PAPER_STARTS_MM, StartConfig, TaskConfig

_LAZY = {"env_config": "buv.envs.factory", "make_env": "buv.envs.factory",
         "mdp_transforms": "buv.envs.factory", "BUVTrackingEnv": "buv.envs.tracking"}


def __getattr__(name: str):
    # the envs pull in torch and TorchRL: imported on first use, so that the schema
    # (buv.config) reads the configs without them
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'buv.envs' has no attribute {name!r}")


__all__ = [
    "BUVTrackingEnv", "EnvConfig", "PAPER_STARTS_MM", "StartConfig", "TaskConfig",
    "env_config", "make_env", "mdp_transforms",
]
