"""buv: steering a biomimetic underwater vehicle onto a target with deep RL (TorchRL).

``buv.make_env(num_envs)`` gives the batched TorchRL env of the paper's MDP; ``import buv``
also registers the gymnasium id ``buv/Tracking-v0`` (one vehicle, same simulator).
"""

from buv.envs import EnvConfig, make_env

__all__ = ["EnvConfig", "make_env"]
__version__ = "0.1.0"
