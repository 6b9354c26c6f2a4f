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
    the transform and masked on (partial) resets."""

    def __init__(self, prob: float, duration: int, seed: int | None):
        self.prob, self.duration = prob, duration
        self.generator = torch.Generator()
        if seed is not None:
            self.generator.manual_seed(int(seed))
        self.countdown: torch.Tensor | None = None

    def _ensure(self, n: int, device) -> None:
        if self.countdown is None or self.countdown.shape[0] != n:
            self.countdown = torch.zeros(n, dtype=torch.int64, device=device)

    def reset(self, mask: torch.Tensor) -> None:
        self._ensure(mask.shape[0], mask.device)
        self.countdown = torch.where(mask, torch.zeros_like(self.countdown), self.countdown)

    def tick(self, n: int, device) -> torch.Tensor:
        """Advance one step; returns the [N] bool mask of vehicles with an active event.
        ``self.started`` marks the vehicles whose event began at this step."""
        self._ensure(n, device)
        countdown = (self.countdown - 1).clamp_min(0)
        self.started = (countdown == 0) & (torch.rand(n, generator=self.generator).to(device) < self.prob)
        self.countdown = torch.where(self.started, torch.full_like(countdown, self.duration), countdown)
        return self.countdown > 0

    @property
    def active(self) -> torch.Tensor | None:
        return None if self.countdown is None else self.countdown > 0

    def randn(self, *shape, device) -> torch.Tensor:
        return torch.randn(*shape, generator=self.generator).to(device)

    def rand(self, *shape, device) -> torch.Tensor:
        return torch.rand(*shape, generator=self.generator).to(device)
