"""DDPG, the paper's algorithm (Algorithm 1): a deterministic actor, one critic, target copies of
both (eq. 19), over TorchRL's ``DDPGLoss``.

The terms are ``DDPGLoss.loss_value`` and ``loss_actor`` (its parts: the value estimator, the
priority weights, the distance and the reduction are the loss's own), with each of the four network
calls made on tensors by a standing network (``buv.algorithms.standing``) instead of a tensordict
module inside a ``params.to_module`` block: the same tensors and the same arithmetic, without the
two swaps per call and the tensordicts around it (``tests/test_learner.py`` checks the values and
gradients against ``loss_value`` and ``loss_actor``, which are the terms for an actor or critic
that does more than call its network). ``|delta|`` is eq. 16's priority (TorchRL's DDPG writes
``delta^2``).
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


@dataclass(frozen=True)
class StandingNets:
    """The networks of the four parameter sets ``DDPGLoss`` swaps into its modules, standing
    (``buv.algorithms.standing``), and the observation and action keys they read."""

    actor: object  # mu, trained by the actor's term
    critic: object  # Q, trained by the critic's term
    detached_critic: object  # Q on detached parameters: the actor's term moves the actor only
    target_actor: object  # mu' (eq. 14's a_{t+1})
    target_critic: object  # Q'
    observation: str
    action: str


def _make_nets(loss: DDPGLoss) -> StandingNets | None:
    """The standing networks, where the actor only calls a network from one observation key to
    the action and the critic one from that key and the action to the value
    (``buv.algorithms.standing.plain_network``: ``buv.models``' ``Actor`` and ``ValueOperator``);
    else None (the terms are then ``loss_value`` and ``loss_actor`` themselves)."""
    from buv.algorithms.standing import plain_network, standing_network

    actor, value = loss.actor_network, loss.value_network
    observation = actor.in_keys[0] if len(actor.in_keys) == 1 else None
    action = actor.out_keys[0] if len(actor.out_keys) == 1 else None
    if (plain_network(actor, [observation], [action]) is None
            or plain_network(value, [observation, action],
                             [loss.tensor_keys.state_action_value]) is None):
        return None
    return StandingNets(standing_network(actor, loss.actor_network_params),
                        standing_network(value, loss.value_network_params),
                        standing_network(value, loss._cached_detached_value_params),
                        standing_network(actor, loss.target_actor_network_params),
                        standing_network(value, loss.target_value_network_params),
                        observation, action)


def standing_nets(loss: DDPGLoss) -> StandingNets | None:
    """``loss``'s standing networks, made once (``buv.algorithms.standing.made_once``)."""
    from buv.algorithms.standing import made_once

    return made_once(loss, _make_nets)


def critic_term(loss: DDPGLoss, batch, nets: StandingNets):
    """``loss.loss_value(batch)``'s loss, with its prediction and TD target: Q on the replay's
    (s, a), Q'(s', mu'(s')) handed to the loss's value estimator, its distance, priority weights
    and reduction."""
    from torchrl.objectives.utils import distance_loss

    obs, action = batch.get(nets.observation), batch.get(nets.action)
    pred = nets.critic(obs.detach(), action.detach()).squeeze(-1)
    next_obs = batch.get(("next", nets.observation))
    next_value = nets.target_critic(next_obs, nets.target_actor(next_obs))
    target = loss.value_estimator.value_estimate(batch, next_value=next_value).squeeze(-1)
    value = distance_loss(pred, target, loss_function=loss.loss_function)
    weights = loss._maybe_get_priority_weight(batch)
    return loss._reduce_loss(value, tensordict=batch, weights=weights), pred, target


def actor_term(loss: DDPGLoss, batch, nets: StandingNets):
    """``loss.loss_actor(batch)[0]``: ``-Q(s, mu(s))`` on the detached critic."""
    obs = batch.get(nets.observation).detach()
    q = nets.detached_critic(obs, nets.actor(obs))
    weights = loss._maybe_get_priority_weight(batch)
    return loss._reduce_loss(-q.squeeze(-1), tensordict=batch, weights=weights)


def compute_terms(loss: DDPGLoss, batch, update_actor: bool) -> LossTerms:
    nets = standing_nets(loss)
    if nets is None:
        critic, meta = loss.loss_value(batch)
        pred, target = meta["pred_value"], meta["target_value"]
    else:
        critic, pred, target = critic_term(loss, batch, nets)
    losses = {CRITIC: critic}
    if update_actor:
        losses[ACTOR] = loss.loss_actor(batch)[0] if nets is None else actor_term(loss, batch, nets)
    return LossTerms(losses=losses, q_mean=pred.mean().detach(),
                     td_error=(pred - target).abs().detach())


def optimizer_groups(cfg: DDPGConfig, loss: DDPGLoss) -> dict[str, OptimizerGroup]:
    return {ACTOR: OptimizerGroup(params_of(loss, "actor_network_params"), cfg.actor_lr),
            CRITIC: OptimizerGroup(params_of(loss, "value_network_params"), cfg.critic_lr)}


ALGORITHM = Algorithm("ddpg", DDPGConfig, build_loss, compute_terms, optimizer_groups)
