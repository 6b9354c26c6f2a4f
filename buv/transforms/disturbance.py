"""Disturbances injected at random moments (section VI, VII-C): on the observed target position,
on the executed fin frequencies, and as pushes on the body (the paper's wooden sticks).

Each is a transform with its own event clock and generator (``seed``), usable in training (robust
training) and in evaluation. Each writes an ``*_active`` flag so plots can mark the events (the
red circles of Figs. 8-9).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite
from torchrl.envs import Transform

from buv.transforms._common import EventClock, reset_mask
from buv.transforms.config import (
    ControlDisturbanceConfig,
    DisturbanceConfig,  # noqa: F401 -- re-exported from its old home
    PushConfig,
    StateDisturbanceConfig,
)


def _flag_spec(spec: Composite, key: str) -> None:
    spec[key] = Bounded(0, 1, shape=(*spec.shape, 1), dtype=torch.bool, device=spec.device)


class _EventTransform(Transform):
    flag_key: str

    def __init__(self, cfg, seed: int | None, **kwargs):
        super().__init__(**kwargs)
        self.clock = EventClock(cfg.prob, cfg.duration, seed, cfg.episode_prob, cfg.gain_min)

    def _gain(self, n: int) -> torch.Tensor | float:
        """[N, 1] each vehicle's magnitude factor this episode (1.0 when it does not vary)."""
        return self.clock.gain[:n, None] if self.clock.varies else 1.0

    def _flag(self, td: TensorDictBase) -> torch.Tensor:
        active = self.clock.active
        if active is None:
            return torch.zeros(*td.batch_size, 1, dtype=torch.bool, device=td.device)
        return active.reshape(*td.batch_size, 1)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self.clock.reset(reset_mask(tensordict, tensordict_reset.batch_size, tensordict_reset.device))
        tensordict_reset.set(self.flag_key, self._flag(tensordict_reset))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        _flag_spec(observation_spec, self.flag_key)
        return observation_spec


class StateDisturbance(_EventTransform):
    """Adds N(0, std) to the observed ``target_body`` x_o, y_o (and recomputes its bearing) while
    an event is active. Place it after ``TrackingReward`` and before ``TrackingState``/the PID."""

    flag_key = "state_disturbance_active"
    stream = "disturbance.state"  # its random stream (buv.seeding)

    def __init__(self, cfg: StateDisturbanceConfig, seed: int | None = None):
        super().__init__(cfg, seed, in_keys=["target_body"], out_keys=["target_body"])
        self.std = cfg.std_mm / 1000.0

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        tb = td.get("target_body")
        n = tb.shape[0]
        active = self.clock.tick(n, tb.device)
        noise = self.clock.randn(n, 2, device=tb.device)
        xy = tb[..., :2] + active[:, None] * self._gain(n) * self.std * noise
        td.set("target_body", torch.cat((xy, torch.atan2(xy[..., 1:2], xy[..., 0:1])), -1))
        td.set(self.flag_key, active[:, None])
        return td


class ControlDisturbance(_EventTransform):
    """Adds N(0, std) to the executed fin frequencies while an event is active (an inverse, i.e.
    action, transform). Put it before ``GompertzShaping`` in a Compose so it acts after the
    shaping, on what the fins receive."""

    flag_key = "control_disturbance_active"
    stream = "disturbance.control"

    def __init__(self, cfg: ControlDisturbanceConfig, seed: int | None = None, action_key: str = "action"):
        super().__init__(cfg, seed, in_keys_inv=[action_key], out_keys_inv=[action_key])
        self.std = cfg.std

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        n = action.shape[0]
        active = self.clock.tick(n, action.device)
        noise = self.clock.randn(n, action.shape[-1], device=action.device)
        return (action + active[:, None] * self._gain(n) * self.std * noise).clamp(-1.0, 1.0)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set(self.flag_key, self._flag(next_tensordict))
        return next_tensordict


class RandomPush(_EventTransform):
    """Writes ``external_wrench`` [N, 3] (body-frame X, Y [N], N [N m]) into the step's input; the
    env applies it over the control period. A push keeps its direction for its duration."""

    flag_key = "push_active"
    stream = "disturbance.push"

    def __init__(self, cfg: PushConfig, seed: int | None = None):
        super().__init__(cfg, seed, in_keys_inv=[], out_keys_inv=[])
        self.cfg = cfg
        self.wrench: torch.Tensor | None = None

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        n, dev = tensordict.batch_size[0], tensordict.device
        active = self.clock.tick(n, dev)
        if self.wrench is None or self.wrench.shape[0] != n:
            self.wrench = torch.zeros(n, 3, device=dev)
        angle = 2 * math.pi * self.clock.rand(n, device=dev)
        fresh = torch.stack((self.cfg.force * torch.cos(angle), self.cfg.force * torch.sin(angle),
                             self.cfg.moment * (2 * self.clock.rand(n, device=dev) - 1)), -1)
        self.wrench = torch.where(self.clock.started[:, None], fresh * self._gain(n), self.wrench)
        tensordict.set("external_wrench", self.wrench * active[:, None])
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set(self.flag_key, self._flag(next_tensordict))
        return next_tensordict
