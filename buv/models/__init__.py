"""The actor and critic networks of Fig. 4 and their TorchRL wrappers."""

from buv.lazy import lazy_names
from buv.models.config import ModelConfig

_LAZY = {"make_actor": "buv.models.factory", "make_critic": "buv.models.factory",
         "unbatched_action_spec": "buv.models.factory", "FusionCritic": "buv.models.networks",
         "actor_trunk": "buv.models.networks", "deterministic_actor_net": "buv.models.networks"}


# the networks pull in torch and TorchRL: imported on first use, so that the schema
# (buv.config) reads ModelConfig without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = [
    "FusionCritic", "ModelConfig", "actor_trunk",
    "deterministic_actor_net", "make_actor", "make_critic", "unbatched_action_spec",
]
