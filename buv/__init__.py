"""buv: steering a biomimetic underwater vehicle onto a target with deep RL (TorchRL).

``buv.make_env(num_envs)`` gives the batched TorchRL env of the paper's MDP; ``import buv``
also registers the gymnasium id ``buv/Tracking-v0`` (one vehicle, same simulator).
"""

import gymnasium as _gym

from buv.envs import EnvConfig, make_env

if "buv/Tracking-v0" not in _gym.registry:
    _gym.register(id="buv/Tracking-v0", entry_point="buv.envs.gym_env:BUVTrackingGymEnv")

__all__ = ["EnvConfig", "make_env"]
__version__ = "0.1.0"
