"""Indirect supervision of eq. 18: execute the PID's action with a decaying probability.

    PRO_t = PRO_0 * decay^t,    PRO_r = max(rand(1), floor)
    a = PID(s_t) if PRO_r <= PRO_t else Actor(s_t) (+ exploration noise)

One draw per vehicle per step. Because of the floor on the *draw*, supervision stops altogether
once PRO_t < floor (the paper's 0.01), rather than fading to zero. The executed action is marked
in ``supervised`` (bool [N, 1]) so that it is stored in the replay buffer, logged and, optionally,
imitated (``aux_weight``, our extension, see ``buv.algorithms.learner``).

Decay: the paper's 0.999 per t, where t counts training steps ("Its value decreases exponentially
with the increase in the training steps"). Our default counts frames (vehicle control steps summed
over the vehicles) with decay 0.99997: PRO_t halves every ln(2)/3e-5 ~ 23,000 frames (~1,450
vector steps of 16 vehicles, the halving period of this project's first prototype, which learned)
and crosses the 0.01 floor after ~150,000 frames, inside the default budget (``total_frames``,
180,000 frames), so the run's last part collects with the actor alone; at 65k frames the PID still
takes ~14% of the actions. That is a far stronger
supervision than eq. 18's. ``unit="steps"`` reads eq. 18 as written: t counts the control steps
of the training loop (Algorithm 1's t; every vehicle acts once per step, so each vehicle sees
PRO_0 0.999^t on its own clock), and ``buv/conf/supervision/pid_per_step.yaml`` is that schedule
(0.999 per step, floor 0.01: PRO_t < 0.01 after ln(0.01)/ln(0.999) = 4,603 steps, 73,648 frames
of 16 vehicles; at 65k frames PRO_t = 0.017).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from buv.policy.config import SupervisionConfig
from buv.policy.exploration import ScheduleCounter, exploring


class SupervisionMixer(ScheduleCounter):
    """Replaces each vehicle's ``action`` by its ``pid_action`` with probability PRO_t (eq. 18)
    while exploring (``ExplorationType.RANDOM`` or no context), and writes ``supervised``
    (bool [..., 1]). Under ``DETERMINISTIC`` (evaluation) the actor's action passes through and
    ``supervised`` is False. With ``enabled=False`` it only writes ``supervised=False`` (the key
    stays present so that every run stores the same keys) and needs no ``pid_action``."""

    def __init__(self, pro0: float = 1.0, decay: float = 0.99997, floor: float = 0.01,
                 unit: str = "frames", *, enabled: bool = True, seed: int = 0,
                 device: torch.device | str | None = None, action_key: NestedKey = "action",
                 pid_key: NestedKey = "pid_action", out_key: NestedKey = "supervised"):
        super().__init__(unit, seed, device)
        self.enabled = bool(enabled)
        self.pro0, self.decay, self.floor = float(pro0), float(decay), float(floor)
        self.action_key, self.pid_key, self.out_key = action_key, pid_key, out_key
        self.in_keys = [action_key, pid_key] if self.enabled else [action_key]
        self.out_keys = [action_key, out_key]

    @classmethod
    def from_config(cls, cfg: SupervisionConfig, *, seed: int = 0,
                    device: torch.device | str | None = None) -> SupervisionMixer:
        return cls(cfg.pro0, cfg.decay, cfg.floor, cfg.unit, enabled=cfg.enabled, seed=seed,
                   device=device)

    def pro_t(self) -> torch.Tensor:
        """PRO_t = PRO_0 decay^t (0 when disabled), a 0-d float32 tensor."""
        if not self.enabled:
            return torch.zeros((), device=self.t.device)
        return (self.pro0 * torch.exp(self.t.double() * math.log(self.decay))).float()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        a = tensordict.get(self.action_key)
        if self.enabled and exploring():
            pro_r = self._draw(torch.rand, (*a.shape[:-1], 1), a).clamp_min(self.floor)
            supervised = pro_r <= self.pro_t().to(a)
            a = torch.where(supervised, tensordict.get(self.pid_key), a)
        else:
            supervised = torch.zeros((*a.shape[:-1], 1), dtype=torch.bool, device=a.device)
        tensordict.set(self.action_key, a)
        tensordict.set(self.out_key, supervised)
        return tensordict


__all__ = ["SupervisionConfig", "SupervisionMixer"]
