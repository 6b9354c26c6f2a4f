"""buv: steering a biomimetic underwater vehicle onto a target with deep RL (TorchRL).

``buv.make_env(num_envs)`` gives the batched TorchRL env of the paper's MDP; ``import buv``
also registers the gymnasium id ``buv/Tracking-v0``: one vehicle through ``gymnasium.make``, the
batched plant through ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``.
``buv.load_policy(run_dir_or_pt)`` gives a trained policy back (``buv.load``: ``policy(obs)``,
``policy.predict(obs)``); ``buv.train_policy(config_or_overrides, run_dir)`` trains one from Python
with the command line's config, ``buv.compose_config(overrides)`` (``buv.api``).
"""

import gymnasium as _gym

if "buv/Tracking-v0" not in _gym.registry:
    _gym.register(id="buv/Tracking-v0", entry_point="buv.envs.gym_env:BUVTrackingGymEnv",
                  vector_entry_point="buv.envs.gym_vector:BUVTrackingVectorEnv")

from buv.lazy import lazy_names

_LAZY = {"EnvConfig": "buv.envs", "make_env": "buv.envs", "load_policy": "buv.load",
         "train_policy": "buv.api", "compose_config": "buv.api"}


# each pulls in torch and the stack: imported on first use, so that importing a light
# submodule (buv.cli answering --help, buv.conf) does not pay for it
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = ["EnvConfig", "compose_config", "load_policy", "make_env", "train_policy"]
__version__ = "0.1.0"
