"""``gymnasium.make_vec("buv/Tracking-v0", num_envs=N, vectorization_mode="vector_entry_point")``:
the batched simulator as a gymnasium ``VectorEnv``, N vehicles in one set of tensors.

Same observation, action and reward as ``buv/Tracking-v0`` (one row per vehicle), with gymnasium
1.x's default autoreset, ``NEXT_STEP``: the step on which a vehicle's episode ends returns its
final observation with ``terminated`` or ``truncated``; on the next step that vehicle's action is
ignored and it returns the first observation of a new episode, reward 0, neither flag. ``info``
carries the raw physical quantities, one row per vehicle (with gymnasium's ``_<key>`` masks).
Observation bounds and ``spec.max_episode_steps`` as ``buv/Tracking-v0``'s (``buv.envs.gym_env``).
``reset(seed=s)`` seeds the whole batch (an int; a vector env of one plant has one stream).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from buv.envs.factory import make_env
from buv.envs.gym_env import INFO_KEYS, HorizonSpec, observation_space


class BUVTrackingVectorEnv(HorizonSpec, VectorEnv):
    """``buv.make_env(num_envs, **overrides)`` behind gymnasium's vector API."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, **overrides):
        self._env = make_env(num_envs, **overrides)
        self.num_envs = num_envs
        self.single_observation_space = observation_space(self._env)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        self._td = None
        self._autoreset = torch.zeros(num_envs, dtype=torch.bool)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and not isinstance(seed, int | np.integer):
            raise ValueError(f"seed={seed!r} is not allowed: seed must be an int or None "
                             "(one plant, one random stream for all its vehicles)")
        super().reset(seed=None if seed is None else int(seed))
        if seed is not None:
            self._env.set_seed(int(seed))
        elif self._td is None:
            self._env.set_seed(int(self.np_random.integers(2**31)))
        self._td = self._env.reset()
        self._autoreset.zero_()
        return self._td.get("observation").numpy().copy(), self._info(self._td)

    def step(self, actions):
        if self._td is None:
            raise RuntimeError("call reset() before step()")
        a = torch.as_tensor(np.asarray(actions, dtype=np.float32)).reshape(self.num_envs, 2)
        nxt = self._env.step(self._td.set("action", a)).get("next")
        reward = nxt.get("reward").squeeze(-1).clone()
        terminated = nxt.get("terminated").squeeze(-1).clone()
        truncated = nxt.get("truncated").squeeze(-1).clone()
        state = nxt.exclude("reward", "done", "terminated", "truncated")
        restart = self._autoreset
        if restart.any():  # the vehicles whose episode ended last step start a new one instead
            state = self._env.reset(state.set("_reset", restart[:, None]))
            reward[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        self._autoreset = terminated | truncated
        self._td = state.exclude("_reset", "done", "terminated", "truncated")
        return (state.get("observation").numpy().copy(), reward.double().numpy(),
                terminated.numpy(), truncated.numpy(), self._info(state))

    def _info(self, td) -> dict[str, Any]:
        info: dict[str, Any] = {}
        for k in INFO_KEYS:
            info[k] = td.get(k).numpy().copy()
            info[f"_{k}"] = np.ones(self.num_envs, dtype=bool)
        return info
