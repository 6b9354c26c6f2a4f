"""The actor and critic networks of Fig. 4 and their TorchRL wrappers."""

from buv.models.factory import ModelConfig, make_actor, make_critic, unbatched_action_spec
from buv.models.networks import FusionCritic, actor_trunk, deterministic_actor_net

__all__ = [
    "FusionCritic", "ModelConfig", "actor_trunk",
    "deterministic_actor_net", "make_actor", "make_critic", "unbatched_action_spec",
]
