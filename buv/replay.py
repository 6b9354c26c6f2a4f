"""The experience database D of Algorithm 1: prioritized (eq. 16) or uniform replay.

Eq. 16 stores ``e_t = |r_t + gamma Q(s_{t+1}, a_{t+1}) - Q(s_t, a_t)|`` with each transition and
samples "learning more where the error is bigger". We use TorchRL's proportional prioritized
buffer (Schaul et al.): P(i) ~ (e_i + eps)^alpha, importance weights (N P(i))^-beta in
``priority_weight`` (which TorchRL's losses apply automatically). New transitions enter with the
current maximum priority; after each update the loop calls ``rb.update_tensordict_priority(batch)``
on the batch whose ``td_error`` the ``Learner`` wrote.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torchrl.data import (
    LazyTensorStorage,
    TensorDictPrioritizedReplayBuffer,
    TensorDictReplayBuffer,
)

from buv.validation import choice, integer, join, number, positive

REPLAY_KINDS = ("prioritized", "uniform")
PRIORITY_KEY = "td_error"  # eq. 16's e_t, written by buv.algorithms.Learner.update


@dataclass
class ReplayConfig:
    """The replay buffer (Hydra: ``replay.*``)."""

    kind: str = "prioritized"  # one of REPLAY_KINDS; Table I "prioritized experience replay"
    size: int = 100_000  # |D| [transitions] (paper: 10,000; the prototype learned with 1e5)
    alpha: float = 0.6  # PER exponent: P(i) ~ (e_i + eps)^alpha; 0 = uniform (Schaul et al.)
    beta: float = 0.4  # PER importance-sampling exponent: w_i ~ (N P(i))^-beta; 1 = unbiased
    eps: float = 1e-6  # PER: added to e_i so that no transition has zero probability

    def validate(self, prefix: str = "replay") -> None:
        choice(join(prefix, "kind"), self.kind, REPLAY_KINDS)
        integer(join(prefix, "size"), self.size, 1)
        number(join(prefix, "alpha"), self.alpha, lo=0)
        number(join(prefix, "beta"), self.beta, 0, 1)
        positive(join(prefix, "eps"), self.eps)


def make_replay_buffer(cfg: ReplayConfig | None = None, batch_size: int = 128,
                       device: torch.device | str = "cpu",
                       generator: torch.Generator | None = None
                       ) -> TensorDictPrioritizedReplayBuffer | TensorDictReplayBuffer:
    """A ``LazyTensorStorage`` of ``cfg.size`` transitions on ``device`` (extend it with a flat
    [N * T] batch of transitions), sampled ``batch_size`` at a time, prioritized on
    ``td_error`` or uniform. ``generator`` (optional) makes sampling independent of torch's global
    RNG; the buffer's ``state_dict()`` holds its contents and the priorities."""
    cfg = ReplayConfig() if cfg is None else cfg
    storage = LazyTensorStorage(cfg.size, device=device)
    if cfg.kind == "prioritized":
        return TensorDictPrioritizedReplayBuffer(
            alpha=cfg.alpha, beta=cfg.beta, eps=cfg.eps, priority_key=PRIORITY_KEY,
            storage=storage, batch_size=batch_size, generator=generator)
    return TensorDictReplayBuffer(storage=storage, batch_size=batch_size, generator=generator)


__all__ = ["PRIORITY_KEY", "REPLAY_KINDS", "ReplayConfig", "make_replay_buffer"]
