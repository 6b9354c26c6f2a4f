"""The experience database D of Algorithm 1: prioritized (eq. 16) or uniform replay.

Eq. 16 stores ``e_t = |r_t + gamma Q(s_{t+1}, a_{t+1}) - Q(s_t, a_t)|`` with each transition and
samples "learning more where the error is bigger". We use TorchRL's proportional prioritized
buffer (Schaul et al.): P(i) ~ (e_i + eps)^alpha, importance weights (N P(i))^-beta in
``priority_weight`` (which TorchRL's losses apply automatically). New transitions enter with the
current maximum priority; after each update the loop calls ``rb.update_tensordict_priority(batch)``
on the batch whose ``td_error`` the ``Learner`` wrote.

``n_steps > 1`` stores n-step transitions instead of eq. 14's one-step ones (Sutton 1988; not the
paper's): ``NStepReturns`` turns each collector batch into ``(s_t, a_t, sum_k gamma^k r_{t+k},
s_{t+m})`` with ``m <= n`` steps (fewer where the episode or the batch ends first) and ``m`` in
``("next", "steps_to_next_obs")``, which the losses' TD(0) estimator turns into the bootstrap
discount ``gamma^m`` (``buv.algorithms.base.STEPS_KEY``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import (
    LazyTensorStorage,
    TensorDictPrioritizedReplayBuffer,
    TensorDictReplayBuffer,
)
from torchrl.data.postprocs import MultiStep

from buv.replay.config import REPLAY_KINDS, ReplayConfig

PRIORITY_KEY = "td_error"  # eq. 16's e_t, written by buv.algorithms.Learner.update
# m of an n-step transition, where the losses' TD(0) estimator reads it (the same key as
# buv.algorithms.base.STEPS_KEY: two layers that import nothing of each other; tests/test_nstep.py)
STEPS_KEY = ("next", "steps_to_next_obs")
DONE_KEYS = ("done", "terminated", "truncated")


class NStepReturns(MultiStep):
    """TorchRL's ``MultiStep`` over a collector batch ``[num_envs, T]`` (time last), with the done
    flags moved with the observation.

    ``MultiStep`` (torchrl 0.15) sums the rewards up to ``n`` steps ahead, stopping at the end of
    an episode, and moves every ``("next", ...)`` entry to the window's last step -- except the
    done keys, which stay those of step ``t``: a window ending on a terminal step (the target
    lost) would then bootstrap from the terminal state. Here ``done`` / ``terminated`` /
    ``truncated`` are those of the window's last step as well, so a terminated window has no
    bootstrap and a truncated one (the time limit, the batch's end) bootstraps from its last
    observation with ``gamma^m``. The summed reward replaces ``("next", "reward")``; the one-step
    reward is kept as ``("next", "original_reward")``; ``m`` goes to ``STEPS_KEY`` ([..., 1])."""

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        out = super().forward(tensordict)
        steps = out.pop("steps_to_next_obs").reshape(out.batch_size)
        out.set(STEPS_KEY, steps.unsqueeze(-1))
        last = torch.arange(out.shape[-1], device=steps.device).expand_as(steps) + steps - 1
        keys = [k for k in DONE_KEYS if k in tensordict["next"].keys()]
        out["next"].update(tensordict["next"].select(*keys).gather(-1, last))
        return out


def make_n_step(n_steps: int, gamma: float) -> NStepReturns | None:
    """The batch transform of ``replay.n_steps`` (None for one-step transitions)."""
    return NStepReturns(gamma=gamma, n_steps=n_steps) if n_steps > 1 else None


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


__all__ = ["PRIORITY_KEY", "REPLAY_KINDS", "STEPS_KEY", "NStepReturns", "ReplayConfig",
           "make_n_step", "make_replay_buffer"]
