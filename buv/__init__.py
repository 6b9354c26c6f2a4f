"""buv: steering a biomimetic underwater vehicle onto a target with deep RL (TorchRL).

``buv.make_env(num_envs)`` gives the batched TorchRL env of the paper's MDP; ``import buv``
also registers the gymnasium id ``buv/Tracking-v0``: one vehicle through ``gymnasium.make``, the
batched plant through ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``.
``buv.load_policy(run_dir_or_pt)`` gives a trained policy back (``buv.load``).
"""

import gymnasium as _gym

from buv.envs import EnvConfig, make_env

if "buv/Tracking-v0" not in _gym.registry:
    _gym.register(id="buv/Tracking-v0", entry_point="buv.envs.gym_env:BUVTrackingGymEnv",
                  vector_entry_point="buv.envs.gym_vector:BUVTrackingVectorEnv")



def __getattr__(name: str):
    # load_policy pulls in the training stack (config, models): imported on first use only
    if name == "load_policy":
        from buv.load import load_policy

        return load_policy
    raise AttributeError(f"module 'buv' has no attribute {name!r}")


__all__ = ["EnvConfig", "load_policy", "make_env"]
__version__ = "0.1.0"
