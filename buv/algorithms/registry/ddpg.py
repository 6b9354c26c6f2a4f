"""DDPG, the paper's algorithm (Algorithm 1): a deterministic actor, one critic, target copies of
both (eq. 19), over TorchRL's ``DDPGLoss``.

Why ``loss_value`` / ``loss_actor`` rather than ``loss(batch)``: eq. 16's priorities are
``|delta|``, whereas TorchRL's DDPG writes ``delta^2``; the adapter reads ``delta`` from the value
loss's metadata.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from buv.algorithms.base import (
    ACTOR,
    CRITIC,
    AlgoConfig,
    Algorithm,
    LossTerms,
    OptimizerGroup,
    params_of,
)

if TYPE_CHECKING:
    from torchrl.objectives import DDPGLoss


@dataclass
class DDPGConfig(AlgoConfig):
    """DDPG (Hydra: ``algo=ddpg``): the shared fields only."""

    name: str = "ddpg"


def build_loss(cfg: DDPGConfig, actor, critic, action_spec) -> DDPGLoss:
    from torchrl.objectives import DDPGLoss  # here: buv.config reads the registry without torch

    # delay_actor: Algorithm 1 keeps a target actor mu' (line 3) for a_{t+1} in eq. 14.
    return DDPGLoss(actor, critic, loss_function=cfg.loss_function, delay_actor=True,
                    delay_value=True)


def compute_terms(loss: DDPGLoss, batch, update_actor: bool) -> LossTerms:
    critic, meta = loss.loss_value(batch)
    losses = {CRITIC: critic}
    if update_actor:
        losses[ACTOR] = loss.loss_actor(batch)[0]
    pred = meta["pred_value"]
    return LossTerms(losses=losses, q_mean=pred.mean().detach(),
                     td_error=(pred - meta["target_value"]).abs().detach())


def optimizer_groups(cfg: DDPGConfig, loss: DDPGLoss) -> dict[str, OptimizerGroup]:
    return {ACTOR: OptimizerGroup(params_of(loss, "actor_network_params"), cfg.actor_lr),
            CRITIC: OptimizerGroup(params_of(loss, "value_network_params"), cfg.critic_lr)}


ALGORITHM = Algorithm("ddpg", DDPGConfig, build_loss, compute_terms, optimizer_groups)
