"""CrossQ (Bhatt et al., "CrossQ: Batch Normalization in Deep Reinforcement Learning for Greater
Sample Efficiency and Simplicity"): SAC without target networks, whose critics are
batch-normalised and evaluate the current and the next state-action batches in one joint forward
pass (so both share the batch statistics), over TorchRL's ``CrossQLoss``.

No target networks: ``target_update`` has nothing to move and is skipped. The batch-normalised
critic is ``buv.models``' generic ``batch_norm`` option of ``make_critic``.

The terms are ``CrossQLoss.forward``'s (its critic loss, actor loss and temperature loss, and
``|delta|``, max over the critics), computed by ``compute_terms`` as SAC's are
(``buv.algorithms.registry.sac``): the actor's two draws as tensor operations on a standing copy
of its network (``buv.algorithms.tanh_normal``; the next state's draw is ``sample``'s, under
``no_grad``, which is the same arithmetic), the critic ensemble's two calls as its batched forward
on tensors (``buv.algorithms.ensemble``: the joint current-and-next batch in training mode, whose
batch statistics move the running ones, the state's draw in evaluation mode under the detached
copy, the critic's mode set around it as ``actor_loss`` sets it). Values, gradients, running
statistics, ``|delta|`` and the generator's position are ``forward``'s bit for bit
(``tests/test_learner.py``). An actor or critic those do not stand for gets
``CrossQLoss.forward`` itself.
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
    from torchrl.objectives import CrossQLoss

    from buv.algorithms.tanh_normal import LeanCalls


@dataclass
class CrossQConfig(EntropyConfig):
    """CrossQ (Hydra: ``algo=crossq``): the shared maximum-entropy knobs only."""

    name: str = "crossq"


def build_loss(cfg: CrossQConfig, actor, critic, action_spec) -> CrossQLoss:
    from torchrl.objectives import CrossQLoss  # here: buv.config reads the registry without torch

    return CrossQLoss(actor, critic, **entropy_loss_kwargs(cfg, action_spec))


def lean_calls(loss: CrossQLoss) -> LeanCalls | None:
    """The calls of ``compute_terms`` for ``loss`` (the actor's network standing, holding the
    loss's actor parameters), or None where they do not stand for the loss's own (then
    ``compute_terms`` is ``CrossQLoss.forward``)."""
    from buv.algorithms.tanh_normal import standing_lean_calls

    return None if loss.deactivate_vmap else standing_lean_calls(loss)


def compute_terms(loss: CrossQLoss, batch, update_actor: bool = True) -> LossTerms:
    """``CrossQLoss.forward(batch)``'s terms (no policy delay: ``update_actor`` is always True)."""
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
    next_obs = batch.get(("next", calls.observation))
    with torch.no_grad():  # qvalue_loss's next action: a draw without pathwise gradients
        next_action, next_log_prob = draw(calls.actor, next_obs)
    # one training-mode pass over the current and the next pairs: they share the batch statistics
    q = calls.critics(loss.qvalue_network_params.get("module"), torch.cat([obs, next_obs]),
                      torch.cat([action, next_action]))
    q_now, q_next = q.split(obs.shape[0], dim=1)
    next_value = (q_next.min(0)[0] - alpha * next_log_prob.unsqueeze(-1)).detach()
    target = loss.value_estimator.value_estimate(batch, next_value=next_value).squeeze(-1)
    pred = q_now.squeeze(-1)
    critic = distance_loss(pred, target.expand_as(pred), loss_function=loss.loss_function).sum(0)
    critic = loss._reduce_loss(critic, tensordict=batch, weights=weights)
    # actor_loss: the state's draw judged by the detached critics' min, on running statistics
    pi, log_prob = draw(calls.actor, obs)
    loss.qvalue_network.eval()
    q_pi = calls.critics(loss._cached_detached_qvalue_params.get("module"), obs, pi)
    loss.qvalue_network.train()
    actor = loss._reduce_loss(alpha * log_prob - q_pi.min(0)[0].squeeze(-1), tensordict=batch,
                              weights=weights)
    log_prob = log_prob.detach()
    temperature = loss.alpha_loss(log_prob=log_prob, tensordict=batch)
    return LossTerms(losses={CRITIC: critic, ACTOR: actor, "alpha": temperature},
                     td_error=(pred - target).abs().detach().max(0)[0],
                     extra={"alpha": alpha, "entropy": (-log_prob).mean()})


ALGORITHM = Algorithm("crossq", CrossQConfig, build_loss, compute_terms, entropy_groups,
                      stochastic=True, critic_batch_norm=True, target_networks=False,
                      label="CrossQ")
