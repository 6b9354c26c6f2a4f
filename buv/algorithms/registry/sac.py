"""SAC (Haarnoja et al.), a baseline of Fig. 7: a TanhNormal actor, twin critics and a tuned
entropy temperature, over TorchRL's ``SACLoss``.

The terms are ``SACLoss.forward``'s (its critic loss, actor loss and temperature loss, and
``|delta|``, max over the critics), computed by ``compute_terms`` in the order ``forward``
computes them, with the loss's own parameter sets, target critics, detached critic copy, value
estimator, distance, priority weights, temperature and reductions. Two kinds of call are made
without TorchRL's machinery around them: the actor's two draws (``buv.algorithms.tanh_normal``,
on a standing copy of its network: no parameter swap, no distribution object) and the critic
ensemble's three calls (its batched forward on tensors, ``buv.algorithms.ensemble``). Values,
gradients, ``|delta|`` and the generator's position are ``forward``'s bit for bit
(``tests/test_learner.py``). An actor or critic those do not stand for (not ``buv.models``'
TanhNormal actor, a critic without an ensemble forward) gets ``SACLoss.forward`` itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from buv.algorithms.base import (
    ACTOR,
    CRITIC,
    Algorithm,
    EntropyConfig,
    LossTerms,
    entropy_groups,
    entropy_loss_kwargs,
    entropy_terms,
)

if TYPE_CHECKING:
    from torchrl.objectives import SACLoss

    from buv.algorithms.tanh_normal import LeanCalls


@dataclass
class SACConfig(EntropyConfig):
    """SAC (Hydra: ``algo=sac``): the shared maximum-entropy knobs only."""

    name: str = "sac"


def build_loss(cfg: SACConfig, actor, critic, action_spec) -> SACLoss:
    from torchrl.objectives import SACLoss  # here: buv.config reads the registry without torch

    return SACLoss(actor, critic, **entropy_loss_kwargs(cfg, action_spec), delay_qvalue=True)


def lean_calls(loss: SACLoss) -> LeanCalls | None:
    """The calls of ``compute_terms`` for ``loss`` (the actor's network standing, holding the
    loss's actor parameters), or None where they do not stand for the loss's own (then
    ``compute_terms`` is ``SACLoss.forward``)."""
    from buv.algorithms.tanh_normal import standing_lean_calls

    return None if loss.skip_done_states or loss._version != 2 else standing_lean_calls(loss)


def compute_terms(loss: SACLoss, batch, update_actor: bool = True) -> LossTerms:
    """``SACLoss.forward(batch)``'s terms (no policy delay: ``update_actor`` is always True)."""
    import torch
    from torchrl.objectives.utils import distance_loss

    from buv.algorithms.standing import made_once
    from buv.algorithms.tanh_normal import draw

    calls = made_once(loss, lean_calls)
    if calls is None:
        return entropy_terms(loss, batch)
    weights = loss._maybe_get_priority_weight(batch)
    alpha = loss._alpha
    obs, action = batch.get(calls.observation), batch.get(loss.tensor_keys.action)
    with torch.no_grad():  # qvalue_v2_loss's target: the next state's draw, the target critics
        next_obs = batch.get(("next", calls.observation))
        next_action, next_log_prob = draw(calls.actor, next_obs)
        q_next = calls.critics(loss.target_qvalue_network_params.get("module"), next_obs,
                               next_action)
        next_value = (q_next - alpha * next_log_prob.unsqueeze(-1)).min(0)[0]
        target = loss.value_estimator.value_estimate(batch, next_value=next_value).squeeze(-1)
    pred = calls.critics(loss.qvalue_network_params.get("module"), obs, action).squeeze(-1)
    critic = distance_loss(pred, target.expand_as(pred), loss_function=loss.loss_function).sum(0)
    critic = loss._reduce_loss(critic, tensordict=batch, weights=weights)
    # actor_loss: the state's draw judged by the detached critics' min
    pi, log_prob = draw(calls.actor, obs)
    q_pi = calls.critics(loss._cached_detached_qvalue_params.get("module"), obs, pi)
    actor = loss._reduce_loss(alpha * log_prob - q_pi.min(0)[0].squeeze(-1), tensordict=batch,
                              weights=weights)
    log_prob = log_prob.detach()
    temperature = loss._reduce_loss(loss._alpha_loss(log_prob=log_prob), tensordict=batch,
                                    weights=weights)
    return LossTerms(losses={CRITIC: critic, ACTOR: actor, "alpha": temperature},
                     td_error=(pred - target).abs().detach().max(0)[0],
                     extra={"alpha": alpha, "entropy": (-log_prob).mean()})


ALGORITHM = Algorithm("sac", SACConfig, build_loss, compute_terms, entropy_groups,
                      stochastic=True)
