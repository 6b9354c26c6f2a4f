"""Exploration noise of eq. 20: Gaussian noise whose std decays exponentially to a floor.

    c_t = max(c_0 * decay^t, floor),    a_t <- clip(a_t + N(0, c_t^2), -1, 1)

The std is computed in closed form from a counter ``t`` held as a tensor buffer, so that the
schedule is part of the module's ``state_dict`` (with the noise generator's state, see
``get_extra_state``): a resumed run continues the same schedule and the same noise stream.

The paper's numbers (0.999 per t, floor 0.01) are for its 600-step epochs and leave ``t``'s unit
open; our defaults count *frames* (vehicle control steps, summed over the batch of vehicles) and
are set against the default budget (``total_frames``, 180,000 frames): decay 0.99999 per frame
brings 0.3 to the 0.1 floor after ln(3)/1e-5 ~ 110,000 frames, about 60% into the run, so that
the policy explores at the floor for the rest of it. What a frame costs in wall time is measured
in docs/performance.md ("Training"), not here.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, exploration_type

from buv.policy.config import NOISE_KINDS, SCHEDULE_UNITS, ExplorationConfig


def exploring() -> bool:
    """Whether random exploration is on: ``ExplorationType.RANDOM`` or no context set (TorchRL's
    rule, as in its ``AdditiveGaussianModule``); deterministic/mode/mean evaluation turns it off."""
    return exploration_type() in (ExplorationType.RANDOM, None)


class ScheduleCounter(TensorDictModuleBase):
    """Base of the annealed modules: a counter ``t`` (int64 buffer), the unit it counts and a
    private ``torch.Generator`` whose state travels in ``state_dict()`` (``get_extra_state``)."""

    def __init__(self, unit: str, seed: int, device: torch.device | str | None = None):
        super().__init__()
        self.unit = unit
        device = torch.device("cpu" if device is None else device)
        self.register_buffer("t", torch.zeros((), dtype=torch.int64, device=device))
        self.generator = torch.Generator(device=device)
        self.generator.manual_seed(int(seed))

    def advance(self, frames: int | torch.Tensor = 0, episodes: int | torch.Tensor = 0,
                steps: int | torch.Tensor = 0) -> None:
        """Move ``t`` by what ``unit`` counts of the collection just made: ``frames`` (vehicle
        control steps summed over the vehicles), ``steps`` (control steps of the training loop:
        all vehicles act once per step, so a step is ``num_envs`` frames; with one vehicle, as in
        the paper's Algorithm 1, a step is a frame) or finished ``episodes``. Tensors are
        accepted (no host sync needed to count finished episodes)."""
        n = {"frames": frames, "steps": steps, "episodes": episodes}[self.unit]
        self.t.add_(torch.as_tensor(n).to(self.t))

    def _draw(self, fn, shape: torch.Size, like: torch.Tensor) -> torch.Tensor:
        g = self.generator
        out = fn(shape, generator=g, device=g.device, dtype=like.dtype)
        return out if out.device == like.device else out.to(like.device)

    def get_extra_state(self) -> dict[str, Any]:
        return {"rng_state": self.generator.get_state()}

    def set_extra_state(self, state: dict[str, Any]) -> None:
        self.generator.set_state(state["rng_state"])


class DecayingGaussianNoise(ScheduleCounter):
    """Adds ``N(0, c_t^2)`` to ``action_key`` and clips to [-1, 1] (eq. 20), only while
    exploring (``ExplorationType.RANDOM`` or no context); under ``DETERMINISTIC`` it is the
    identity. Noise is drawn from the module's own generator, on ``device``."""

    def __init__(self, c0: float = 0.3, decay: float = 0.99999, floor: float = 0.1,
                 unit: str = "frames", *, seed: int = 0, device: torch.device | str | None = None,
                 action_key: NestedKey = "action", low: float = -1.0, high: float = 1.0):
        super().__init__(unit, seed, device)
        self.c0, self.decay, self.floor = float(c0), float(decay), float(floor)
        self.low, self.high = float(low), float(high)
        self.action_key = action_key
        self.in_keys = [action_key]
        self.out_keys = [action_key]

    @classmethod
    def from_config(cls, cfg: ExplorationConfig, *, seed: int = 0,
                    device: torch.device | str | None = None) -> DecayingGaussianNoise:
        return cls(cfg.c0, cfg.decay, cfg.floor, cfg.unit, seed=seed, device=device)

    def std(self) -> torch.Tensor:
        """c_t = max(c_0 decay^t, floor), a 0-d float32 tensor (computed in float64)."""
        c = self.c0 * torch.exp(self.t.double() * math.log(self.decay))
        return c.clamp_min(self.floor).float()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploring():
            a = tensordict.get(self.action_key)
            noise = self._draw(torch.randn, a.shape, a)
            tensordict.set(self.action_key,
                           (a + self.std().to(a) * noise).clamp(self.low, self.high))
        return tensordict


__all__ = ["DecayingGaussianNoise", "ExplorationConfig", "NOISE_KINDS", "SCHEDULE_UNITS",
           "ScheduleCounter", "exploring"]
