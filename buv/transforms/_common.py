"""Small helpers shared by the transforms."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase


def reset_mask(tensordict: TensorDictBase | None, batch_size: torch.Size, device) -> torch.Tensor:
    """The [N] bool mask of vehicles being reset (all of them when no ``_reset`` entry is given)."""
    mask = None if tensordict is None else tensordict.get("_reset", None)
    if mask is None:
        return torch.ones(batch_size, dtype=torch.bool, device=device)
    return mask.reshape(batch_size)


class EventClock:
    """Random events per vehicle: each inactive vehicle starts an event with probability ``prob``
    per control step; an event lasts ``duration`` steps. State is a countdown per vehicle, kept in
    the transform and masked on (partial) resets.

    A training distribution can vary the disturbance per episode: each (vehicle, episode) has
    events at all with probability ``episode_prob`` and a magnitude ``gain`` drawn uniformly in
    [``gain_min``, 1] (the transform scales its noise or push by it). Both are drawn at reset, and
    only when they vary (``episode_prob < 1`` or ``gain_min < 1``), so a fixed disturbance draws
    exactly what it drew before they existed."""

    def __init__(self, prob: float, duration: int, seed: int | None, episode_prob: float = 1.0,
                 gain_min: float = 1.0):
        self.prob, self.duration = prob, duration
        self.episode_prob, self.gain_min = episode_prob, gain_min
        self.generator = torch.Generator()
        if seed is not None:
            self.generator.manual_seed(int(seed))
        self.countdown: torch.Tensor | None = None
        self.allowed: torch.Tensor | None = None  # [N] bool: this episode has events (episode_prob)
        self.gain: torch.Tensor | None = None  # [N] this episode's magnitude factor

    @property
    def varies(self) -> bool:
        return self.episode_prob < 1.0 or self.gain_min < 1.0

    def _ensure(self, n: int, device) -> None:
        if self.countdown is None or self.countdown.shape[0] != n:
            self.countdown = torch.zeros(n, dtype=torch.int64, device=device)
            self.allowed = torch.ones(n, dtype=torch.bool, device=device)
            self.gain = torch.ones(n, device=device)

    def reset(self, mask: torch.Tensor) -> None:
        self._ensure(mask.shape[0], mask.device)
        self.countdown = torch.where(mask, torch.zeros_like(self.countdown), self.countdown)
        if self.varies:
            n, dev = mask.shape[0], mask.device
            allowed = torch.rand(n, generator=self.generator).to(dev) < self.episode_prob
            gain = self.gain_min + (1.0 - self.gain_min) * torch.rand(n, generator=self.generator).to(dev)
            self.allowed = torch.where(mask, allowed, self.allowed)
            self.gain = torch.where(mask, gain, self.gain)

    def tick(self, n: int, device) -> torch.Tensor:
        """Advance one step; returns the [N] bool mask of vehicles with an active event.
        ``self.started`` marks the vehicles whose event began at this step."""
        self._ensure(n, device)
        countdown = (self.countdown - 1).clamp_min(0)
        self.started = (countdown == 0) & (torch.rand(n, generator=self.generator).to(device) < self.prob)
        if self.varies:
            self.started = self.started & self.allowed
        self.countdown = torch.where(self.started, torch.full_like(countdown, self.duration), countdown)
        return self.countdown > 0

    @property
    def active(self) -> torch.Tensor | None:
        return None if self.countdown is None else self.countdown > 0

    def randn(self, *shape, device) -> torch.Tensor:
        return torch.randn(*shape, generator=self.generator).to(device)

    def rand(self, *shape, device) -> torch.Tensor:
        return torch.rand(*shape, generator=self.generator).to(device)
