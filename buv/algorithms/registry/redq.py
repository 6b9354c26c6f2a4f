"""REDQ (Chen et al., "Randomized Ensembled Double Q-Learning: Learning Fast Without a Model"):
SAC with an ensemble of ``num_qvalue_nets`` critics whose target is the min over a random subset
of ``sub_sample_len`` of them, over TorchRL's ``REDQLoss``.

REDQ's point is a high update-to-data ratio (the paper's G = 20), which is ``collector.utd_ratio``
here, not an algorithm knob. ``REDQLoss`` writes ``delta^2`` (max over the ensemble) to
``td_error``; the adapter turns it into eq. 16's ``|delta|``. The random subset is drawn from
torch's global generator, which ``python -m buv.train`` seeds from the run's seed.

The terms are ``REDQLoss.forward``'s, computed by ``compute_terms`` in its order with the loss's
own parameter sets, subset draw, value estimator, distance, temperature, weights and
reductions. Its two vmapped calls are made as batched forwards on tensors: the actor
under its stacked online and target parameters (``buv.models.stacked_forward``, the arithmetic
vmap runs) with the draw of ``buv.algorithms.tanh_normal``, and the 22 critic evaluations by the
ensemble's forward without the tensordicts around it, in three calls where ``forward`` makes one
over the parameter sets concatenated: the backward of that one call computes weight gradients
for all 22 sets and input gradients through the two targets, of which no trained parameter gets
anything (its cost: docs/performance.md, "REDQ's critics by parameter set"). Values, gradients,
``|delta|`` and the generator's position are ``forward``'s bit for bit (``tests/test_learner.py``;
where ``forward``'s critic loss passes zeros to the actor through the targets, these pass none);
an actor or critic those do not stand for keeps ``REDQLoss.forward`` itself.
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
)
from buv.algorithms.standing import made_once
from buv.validation import integer, join, number, positive

if TYPE_CHECKING:
    from torchrl.objectives import REDQLoss

    from buv.algorithms.tanh_normal import LeanCalls


@dataclass
class REDQConfig(EntropyConfig):
    """REDQ (Hydra: ``algo=redq``)."""

    name: str = "redq"
    num_qvalue_nets: int = 10  # N: critics in the ensemble (the paper's 10)
    sub_sample_len: int = 2  # M: critics drawn for each target's min (the paper's 2)
    min_alpha: float = 0.1  # lower bound on the temperature alpha (TorchRL's default)
    max_alpha: float = 10.0  # upper bound on alpha (TorchRL's default)

    def validate(self, prefix: str = "algo") -> None:
        super().validate(prefix)
        integer(join(prefix, "sub_sample_len"), self.sub_sample_len, 1, self.num_qvalue_nets)
        positive(join(prefix, "max_alpha"), self.max_alpha)
        number(join(prefix, "min_alpha"), self.min_alpha, 0, self.max_alpha, lo_open=True)


def build_loss(cfg: REDQConfig, actor, critic, action_spec) -> REDQLoss:
    from torchrl.objectives import REDQLoss  # here: buv.config reads the registry without torch

    loss = REDQLoss(actor, critic, **entropy_loss_kwargs(cfg, action_spec),
                    sub_sample_len=cfg.sub_sample_len, min_alpha=cfg.min_alpha,
                    max_alpha=cfg.max_alpha, delay_qvalue=True)
    loss.target_entropy  # noqa: B018 -- registers its lazy buffer now, so that a fresh loss
    return loss  # loads the state_dict of a trained one


def lean_calls(loss: REDQLoss) -> LeanCalls | None:
    """The calls of ``compute_terms`` for ``loss``, or None where they do not stand for the
    loss's own (then ``compute_terms`` is ``REDQLoss.forward``)."""
    from buv.algorithms.tanh_normal import lean_calls as tanh_normal_calls

    calls = tanh_normal_calls(loss)
    return None if calls is None or loss.gSDE else calls


def compute_terms(loss: REDQLoss, batch, update_actor: bool) -> LossTerms:
    """``REDQLoss.forward(batch)``'s terms (every term every update)."""
    calls = made_once(loss, lean_calls)
    if calls is None:
        out = loss(batch)  # writes delta^2, max over the ensemble, to batch["td_error"]
        return LossTerms(losses={CRITIC: out["loss_qvalue"], ACTOR: out["loss_actor"],
                                 "alpha": out["loss_alpha"]},
                         td_error=batch.get("td_error").detach().sqrt(),
                         extra={"alpha": out["alpha"].detach(),
                                "entropy": out["entropy"].detach()})
    import torch
    from torchrl.objectives.utils import distance_loss

    from buv.algorithms.tanh_normal import draw_from
    from buv.models.networks import stacked_forward

    n, m = loss.num_qvalue_nets, loss.sub_sample_len
    subset = torch.randperm(n)[:m].sort()[0]
    selected = loss.target_qvalue_network_params[subset]
    # the actor on the state (online parameters) and on the next state (target parameters)
    params = torch.stack([loss.actor_network_params.get(calls.actor_key),
                          loss.target_actor_network_params.get(calls.actor_key)], 0)
    obs, next_obs = batch.get(calls.observation), batch.get(("next", calls.observation))
    sample, log_prob = draw_from(*stacked_forward(calls.actor, params, torch.stack([obs, next_obs])))
    # the critics: the detached ensemble on pi(s), the subset's targets on pi(s'), the ensemble
    # on (s, a). forward makes them one call over the three parameter sets concatenated; here
    # they are three, each set's products the same, so that the backward computes no weight
    # gradient for the 12 sets without one and no input gradient through the targets (no trained
    # parameter's gradient passes through them: their parameters and pi(s')'s are not trained)
    action = batch.get(loss.tensor_keys.action)
    q_actor = calls.critics(loss._cached_detach_qvalue_network_params.get("module"),
                            obs.expand(n, *obs.shape), sample[0].expand(n, *action.shape))
    with torch.no_grad():
        q_next = calls.critics(selected.get("module"), next_obs.expand(m, *next_obs.shape),
                               sample[1].expand(m, *action.shape))
    pred = calls.critics(loss.qvalue_network_params.get("module"), obs.expand(n, *obs.shape),
                         action.expand(n, *action.shape))
    q_actor, q_next, pred = q_actor.squeeze(-1), q_next.squeeze(-1), pred.squeeze(-1)
    log_prob_actor, log_prob_next = log_prob.unbind(0)
    alpha = loss.alpha  # clamped to [min_alpha, max_alpha], no grad
    loss_actor = -(q_actor - alpha * log_prob_actor)
    next_value = (q_next - alpha * log_prob_next).min(0)[0]
    target = loss.value_estimator.value_estimate(
        batch, next_value=next_value.unsqueeze(-1)).squeeze(-1)
    loss_critic = distance_loss(pred, target.expand_as(pred), loss_function=loss.loss_function)
    loss_alpha = loss._loss_alpha(log_prob)
    as_loss = batch.unsqueeze(0)  # forward reduces over the batch with a leading ensemble dim
    weights = loss._maybe_get_priority_weight(as_loss)
    losses = {name: loss._reduce_loss(value, as_loss, weights=weights) for name, value in
              ((CRITIC, loss_critic), (ACTOR, loss_actor), ("alpha", loss_alpha))}
    delta2 = (pred - target).pow(2).detach().max(0)[0]  # what forward writes to td_error
    return LossTerms(losses=losses, td_error=delta2.sqrt(),
                     extra={"alpha": alpha, "entropy": -log_prob.detach().mean()})


ALGORITHM = Algorithm("redq", REDQConfig, build_loss, compute_terms, entropy_groups,
                      stochastic=True)
