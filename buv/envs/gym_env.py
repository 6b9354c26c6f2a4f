"""``buv/Tracking-v0``: one vehicle as a gymnasium env, through the same simulator and transforms.

Any gymnasium client can train on it; it is also the single-vehicle baseline of ``buv.bench``.
Observation: the scaled MDP state of eq. 5 (6 floats; more with ``observation.history`` or
``.previous_action``, see ``buv.transforms.state``); action: the two fin frequencies in [-1, 1];
reward: eq. 7 (``TrackingReward``). ``info`` carries the raw physical quantities.
The observation space is bounded where the physics bounds an entry
(``buv.transforms.state.observation_bounds``), +-inf elsewhere. The env truncates an episode itself
at ``task.max_steps``; its ``spec.max_episode_steps`` says that number (it follows a
``task.max_steps`` override), and the registered spec has none, so that ``gymnasium.make`` adds no
second, disagreeing ``TimeLimit``.
``render_mode="rgb_array"`` returns a top-down picture (``buv.envs.render``) from ``render()``;
``"human"`` shows it in a matplotlib window at every step, at the control rate.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.registration import EnvSpec
from tensordict import TensorDict

from buv.envs.factory import make_env, seed_env
from buv.envs.render import render_scene, scene_of
from buv.transforms.state import observation_bounds

INFO_KEYS = ("vehicle_pose", "vehicle_velocity", "target_body", "fin_command", "in_view",
             "in_tolerance", "reached", "steps_to_reach")


def observation_space(env) -> gym.spaces.Box:
    """One vehicle's observation space of a ``make_env`` env (bounded where the physics is)."""
    low, high = observation_bounds(env.env_config.observation)
    return gym.spaces.Box(low.numpy(), high.numpy(), dtype=np.float32)


class HorizonSpec:
    """``spec``: the one gymnasium sets (``make``), with ``max_episode_steps`` = the env's own
    ``task.max_steps``, at which it truncates."""

    _spec: EnvSpec | None = None

    @property
    def spec(self) -> EnvSpec | None:
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        steps = self._env.env_config.task.max_steps
        self._spec = None if value is None else dataclasses.replace(value, max_episode_steps=steps)


class BUVTrackingGymEnv(HorizonSpec, gym.Env):
    """Single-vehicle gymnasium view of ``buv.make_env(1, **overrides)``."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, **overrides):
        super().__init__()
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r} is not allowed: render_mode must be "
                             f"None or one of {self.metadata['render_modes']}")
        self._env = make_env(1, **overrides)
        self.observation_space = observation_space(self._env)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.render_mode = render_mode
        self.metadata = {**self.metadata,  # one frame per control step
                         "render_fps": 1.0 / self._env.env_config.sim.control_dt}
        self._td: TensorDict | None = None
        self._window = None  # human mode: (figure, image)

    def _info(self, td) -> dict[str, Any]:
        return {k: td.get(k)[0].numpy() for k in INFO_KEYS}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            seed_env(self._env, int(seed))
        elif self._td is None:
            seed_env(self._env, int(self.np_random.integers(2**31)))
        self._td = self._env.reset()
        if self.render_mode == "human":
            self.render()
        return self._td.get("observation")[0].numpy().copy(), self._info(self._td)

    def step(self, action):
        if self._td is None:
            raise RuntimeError("call reset() before step()")
        try:
            a = np.asarray(action, dtype=np.float32)
        except (TypeError, ValueError) as err:
            raise ValueError(f"action={action!r} is not allowed: the action must be 2 numbers "
                             "(the fin frequencies f_1, f_2 in [-1, 1])") from err
        if a.shape != (2,):
            raise ValueError(f"action of shape {a.shape} is not allowed: the action must have "
                             "shape (2,) (the fin frequencies f_1, f_2 in [-1, 1])")
        if not np.isfinite(a).all():  # checked here: the batched env checks after its step
            raise ValueError(f"action={a.tolist()} is not allowed: the fin frequencies must be "
                             "finite numbers in [-1, 1] (the env's state is unchanged)")
        a = torch.from_numpy(a).reshape(1, 2)
        td = self._env.step(self._td.set("action", a))
        nxt = td.get("next")
        self._td = nxt.exclude("reward", "done", "terminated", "truncated")
        obs = nxt.get("observation")[0].numpy().copy()
        if self.render_mode == "human":
            self.render()
        return (obs, float(nxt.get("reward")[0, 0]), bool(nxt.get("terminated")[0, 0]),
                bool(nxt.get("truncated")[0, 0]), self._info(nxt))

    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self._td is None:
            return None
        t = float(self._td.get("step_count")[0]) * self._env.env_config.sim.control_dt
        frame = render_scene(scene_of(self._td, self._env.env_config, label=f"t = {t:5.2f} s"))
        if self.render_mode == "rgb_array":
            return frame
        import matplotlib.pyplot as plt

        if self._window is None or not plt.fignum_exists(self._window[0].number):
            fig, ax = plt.subplots(figsize=(5, 5))
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
            plt.show(block=False)
        self._window[1].set_data(frame)
        self._window[0].canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])
        return None

    def close(self):
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None
