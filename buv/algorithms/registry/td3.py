"""TD3 (Fujimoto et al.), a baseline of Fig. 7: twin critics, a delayed actor and target-policy
smoothing, over TorchRL's ``TD3Loss``.

The actor loss, the actor's step and its target update happen on every ``policy_delay``-th
learner update only (computing and discarding the actor loss would waste a third of the step).
``TD3Loss.value_loss`` writes no ``td_error``: the adapter takes ``|delta|`` (max over the twin
critics) from its metadata.

The actor's term is TD3's ``-Q_1(s, pi(s))`` on the first critic, as ``TD3Loss.actor_loss``
defines it, but evaluated on that critic alone: ``actor_loss`` runs the whole vmapped ensemble on
``pi(s)`` and keeps row 0, so every actor update paid a second critic's forward and backward for
nothing (docs/performance.md, "TorchRL's losses against their floors"). ``actor_term`` uses the
loss's own parameters, detached critic copy, priority weights and reduction, so its value and
gradient are ``actor_loss``'s (``tests/test_learner.py`` checks both against it).

The critic's term is ``TD3Loss.value_loss`` (``critic_term``: the same smoothing noise, drawn
first, the loss's parameter sets, value estimator, distance and reduction). Both terms call the
networks on tensors (``lean_calls``): the actor and its target as standing networks
(``buv.algorithms.standing``) instead of inside ``params.to_module`` blocks, the critics by their
ensemble forward (``buv.algorithms.ensemble``) instead of through tensordicts expanded over the
ensemble, the bootstrap value handed to the estimator instead of written into a shallow copy of
the batch; ``tests/test_learner.py`` checks them bit for bit against ``value_loss``, and four
updates against TorchRL's own methods, which the terms are for an actor or critic the lean calls
do not stand for.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from buv.algorithms.base import (
    ACTOR,
    CRITIC,
    AlgoConfig,
    Algorithm,
    LossTerms,
    OptimizerGroup,
    loss_action_spec,
    params_of,
)
from buv.validation import integer, join, number

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from torch import nn
    from torchrl.objectives import TD3Loss


@dataclass
class TD3Config(AlgoConfig):
    """TD3 (Hydra: ``algo=td3``)."""

    name: str = "td3"
    num_qvalue_nets: int = 2  # twin critics: the min over them in the target
    policy_delay: int = 2  # actor (and its target) updated every policy_delay learner updates
    policy_noise: float = 0.2  # std of the target-policy smoothing noise [action units]
    noise_clip: float = 0.5  # clip of that noise [action units]

    def validate(self, prefix: str = "algo") -> None:
        super().validate(prefix)
        for name in ("num_qvalue_nets", "policy_delay"):
            integer(join(prefix, name), getattr(self, name), 1)
        for name in ("policy_noise", "noise_clip"):
            number(join(prefix, name), getattr(self, name), lo=0, unit="[action units]")


def build_loss(cfg: TD3Config, actor, critic, action_spec) -> TD3Loss:
    from torchrl.objectives import TD3Loss  # here: buv.config reads the registry without torch

    if action_spec is None:
        raise ValueError("TD3 needs the action spec (target-policy smoothing is clamped to it)")
    return TD3Loss(actor, critic, action_spec=loss_action_spec(action_spec),
                   num_qvalue_nets=cfg.num_qvalue_nets, policy_noise=cfg.policy_noise,
                   noise_clip=cfg.noise_clip, loss_function=cfg.loss_function,
                   delay_actor=True, delay_qvalue=True)


@dataclass(frozen=True)
class LeanCalls:
    """What TD3's terms call instead of TorchRL's machinery: the networks of pi and pi' standing
    on the loss's actor parameter sets (``buv.algorithms.standing``), the critics' ensemble
    forward (``buv.algorithms.ensemble``), the first critic's detached parameters (an ensemble of
    one, for the actor's term) and the observation key both read."""

    actor: nn.Module
    target_actor: nn.Module
    critics: Callable
    first_critic: TensorDictBase
    observation: str


def lean_calls(loss: TD3Loss) -> LeanCalls | None:
    """``loss``'s calls for lean terms, where its actor only calls a network from one observation
    key to the action (``buv.models``' deterministic ``Actor``: no projection onto the spec,
    ``buv.algorithms.standing.plain_network``) and its critics have an ensemble forward on that
    observation and the action; else None (the terms are then ``value_loss`` and ``actor_loss``
    themselves)."""
    from buv.algorithms.ensemble import ensemble_forward_of
    from buv.algorithms.standing import plain_network, standing_network

    actor, critics, action = loss.actor_network, ensemble_forward_of(loss), loss.tensor_keys.action
    observation = actor.in_keys[0] if len(actor.in_keys) == 1 else None
    if (critics is None or plain_network(actor, [observation], [action]) is None
            or list(loss.qvalue_network.in_keys) != [observation, action]):
        return None
    return LeanCalls(standing_network(actor, loss.actor_network_params),
                     standing_network(actor, loss.target_actor_network_params),
                     critics, loss._cached_detach_qvalue_network_params.get("module")[:1],
                     observation)


def critic_term(loss: TD3Loss, batch, calls: LeanCalls):
    """``loss.value_loss(batch)``: the loss, the critics' predictions [E, B] and the TD target [B].

    ``value_loss``'s calls in its order, on tensors (the smoothing noise drawn first, then pi' on
    the next observation, the target critics' min, the critics on (s, a)), with ``TD3Loss``'s own
    noise scale and clip, action bounds, parameter sets, value estimator, distance, priority
    weights and reduction, so that nothing of the loss's definition is restated beyond the order
    of its calls; the equality test pins that."""
    import torch
    from torchrl.objectives.utils import distance_loss

    weights = loss._maybe_get_priority_weight(batch)
    obs, act = batch.get(calls.observation), batch.get(loss.tensor_keys.action)
    noise = (torch.randn_like(act) * loss.policy_noise).clamp(-loss.noise_clip, loss.noise_clip)
    with torch.no_grad():
        next_obs = batch.get(("next", calls.observation))
        next_action = (calls.target_actor(next_obs) + noise).clamp(loss.min_action,
                                                                   loss.max_action)
        next_q = calls.critics(loss.target_qvalue_network_params.get("module"), next_obs,
                               next_action)
        next_value = next_q.squeeze(-1).min(0)[0]
    pred = calls.critics(loss.qvalue_network_params.get("module"), obs, act).squeeze(-1)
    target = loss.value_estimator.value_estimate(batch, next_value=next_value.unsqueeze(-1))
    target = target.squeeze(-1)
    value = distance_loss(pred, target.expand_as(pred), loss_function=loss.loss_function).sum(0)
    return loss._reduce_loss(value, tensordict=batch, weights=weights), pred, target


def actor_term(loss: TD3Loss, batch, calls: LeanCalls):
    """``loss.actor_loss(batch)[0]``, ``-Q_1(s, pi(s))``, with the first critic called alone
    instead of the ensemble (whose other rows ``actor_loss`` discards), on its detached
    parameters, with the loss's priority weights and reduction."""
    obs = batch.get(calls.observation)
    q = calls.critics(calls.first_critic, obs, calls.actor(obs))[0].squeeze(-1)
    return loss._reduce_loss(-q, tensordict=batch, weights=loss._maybe_get_priority_weight(batch))


def compute_terms(loss: TD3Loss, batch, update_actor: bool) -> LossTerms:
    from buv.algorithms.standing import made_once

    calls = made_once(loss, lean_calls)
    if calls is None:
        critic, meta = loss.value_loss(batch)
        pred, target = meta["pred_value"], meta["target_value"]
    else:
        critic, pred, target = critic_term(loss, batch, calls)  # pred: [num_qvalue_nets, B]
    losses = {CRITIC: critic}
    if update_actor:
        losses[ACTOR] = (loss.actor_loss(batch)[0] if calls is None
                         else actor_term(loss, batch, calls))
    pred = pred.detach()
    td = (pred - target.detach()).abs().amax(0)
    return LossTerms(losses=losses, q_mean=pred.mean(), td_error=td)


def optimizer_groups(cfg: TD3Config, loss: TD3Loss) -> dict[str, OptimizerGroup]:
    return {ACTOR: OptimizerGroup(params_of(loss, "actor_network_params"), cfg.actor_lr),
            CRITIC: OptimizerGroup(params_of(loss, "qvalue_network_params"), cfg.critic_lr)}


def policy_delay(cfg: TD3Config) -> int:
    return cfg.policy_delay


ALGORITHM = Algorithm("td3", TD3Config, build_loss, compute_terms, optimizer_groups,
                      policy_delay=policy_delay)
