"""TD3 (Fujimoto et al.), a baseline of Fig. 7: twin critics, a delayed actor and target-policy
smoothing, over TorchRL's ``TD3Loss``.

The actor loss, the actor's step and its target update happen on every ``policy_delay``-th
learner update only (computing and discarding the actor loss would waste a third of the step).
``TD3Loss.value_loss`` writes no ``td_error``: the adapter takes ``|delta|`` (max over the twin
critics) from its metadata.

The actor's term is TD3's ``-Q_1(s, pi(s))`` on the first critic, as ``TD3Loss.actor_loss``
defines it, but evaluated on that critic alone: ``actor_loss`` runs the whole vmapped ensemble on
``pi(s)`` and keeps row 0, so every actor update paid a second critic's forward and backward for
nothing (docs/performance.md, "TorchRL's losses against their floors"). ``actor_loss_first_critic``
uses the loss's own parameters, detached critic copy, critic caller, priority weights and
reduction, so its value and gradient are ``actor_loss``'s (``tests/test_learner.py`` checks both
against it).

The critic's term is ``TD3Loss.value_loss`` (``critic_term``: the same smoothing noise, drawn
first, the loss's critic callers, value estimator, distance and reduction), with the actor and its
target called as standing modules (``buv.algorithms.standing``) instead of inside
``params.to_module`` blocks, and the bootstrap value handed to the estimator instead of written
into a shallow copy of the batch; ``tests/test_learner.py`` checks it bit for bit against
``value_loss``.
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
    loss_action_spec,
    params_of,
)
from buv.validation import integer, join, number

if TYPE_CHECKING:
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


def _make_actors(loss: TD3Loss) -> tuple:
    from buv.algorithms.standing import standing

    return (standing(loss.actor_network, loss.actor_network_params),
            standing(loss.actor_network, loss.target_actor_network_params))


def standing_actors(loss: TD3Loss) -> tuple:
    """(pi, pi') of ``loss`` as standing modules, made once."""
    from buv.algorithms.standing import made_once

    return made_once(loss, _make_actors)


def critic_term(loss: TD3Loss, batch):
    """``loss.value_loss(batch)``: the loss, the critics' predictions [E, B] and the TD target [B].

    Reads ``TD3Loss``'s members (smoothing noise and its clip, action bounds, critic callers,
    value estimator, priority weights, reduction) so that nothing of the loss's definition is
    restated beyond the order of its calls; the equality test pins that."""
    import torch
    from torchrl.envs.utils import step_mdp
    from torchrl.objectives.utils import distance_loss

    keys, n = loss.tensor_keys, loss.num_qvalue_nets
    weights = loss._maybe_get_priority_weight(batch)
    act = batch.get(keys.action)
    noise = (torch.randn_like(act) * loss.policy_noise).clamp(-loss.noise_clip, loss.noise_clip)
    _, target_actor = standing_actors(loss)
    with torch.no_grad():
        next_td = target_actor(step_mdp(batch).select(*loss.actor_network.in_keys, strict=False))
        next_td.set(keys.action, (next_td.get(keys.action) + noise).clamp(loss.min_action,
                                                                          loss.max_action))
        next_td = next_td.select(*loss.qvalue_network.in_keys, strict=False)
        next_q = loss._vmap_qvalue_network00(next_td.expand(n, *next_td.batch_size),
                                             loss.target_qvalue_network_params)
        next_value = next_q.get(keys.state_action_value).squeeze(-1).min(0)[0]
    td = batch.select(*loss.qvalue_network.in_keys, strict=False)
    pred = loss._vmap_qvalue_network00(td.expand(n, *batch.batch_size), loss.qvalue_network_params)
    pred = pred.get(keys.state_action_value).squeeze(-1)
    target = loss.value_estimator.value_estimate(batch, next_value=next_value.unsqueeze(-1))
    target = target.squeeze(-1)
    value = distance_loss(pred, target.expand_as(pred), loss_function=loss.loss_function).sum(0)
    return loss._reduce_loss(value, tensordict=batch, weights=weights), pred, target


def actor_loss_first_critic(loss: TD3Loss, batch):
    """``loss.actor_loss(batch)[0]`` with the first critic called alone instead of the ensemble.

    Reads ``TD3Loss``'s private members (its detached critic parameters, priority weights and
    reduction) so that nothing of the loss's definition is restated here; a TorchRL release that
    changes them fails the equality test rather than training something else."""
    actor, _ = standing_actors(loss)
    td = actor(batch.select(*loss.actor_network.in_keys, strict=False))
    critic0 = loss._cached_detach_qvalue_network_params[:1]  # an ensemble of one
    td = td.select(*loss.qvalue_network.in_keys, strict=False).expand(1, *td.batch_size)
    td = loss._vmap_qvalue_network00(td, critic0)  # batched where the critic allows (ensemble.py)
    q = td.get(loss.tensor_keys.state_action_value)[0].squeeze(-1)
    return loss._reduce_loss(-q, tensordict=batch, weights=loss._maybe_get_priority_weight(batch))


def compute_terms(loss: TD3Loss, batch, update_actor: bool) -> LossTerms:
    critic, pred, target = critic_term(loss, batch)  # pred: [num_qvalue_nets, B]
    losses = {CRITIC: critic}
    if update_actor:
        losses[ACTOR] = actor_loss_first_critic(loss, batch)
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
