"""The actor and critic networks of Fig. 4 and their TorchRL wrappers."""

from buv.models.config import ModelConfig

_LAZY = {"make_actor": "buv.models.factory", "make_critic": "buv.models.factory",
         "unbatched_action_spec": "buv.models.factory", "FusionCritic": "buv.models.networks",
         "actor_trunk": "buv.models.networks", "deterministic_actor_net": "buv.models.networks"}


def __getattr__(name: str):
    # the networks pull in torch and TorchRL: imported on first use, so that the schema
    # (buv.config) reads ModelConfig without them
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'buv.models' has no attribute {name!r}")


__all__ = [
    "FusionCritic", "ModelConfig", "actor_trunk",
    "deterministic_actor_net", "make_actor", "make_critic", "unbatched_action_spec",
]
