"""``make_loss``: one factory over the registry ``name -> builder`` of TorchRL loss modules.

The algorithm is data (``AlgoConfig.name``), not a fork of the training code: each builder returns
a TorchRL loss with a TD(0) value estimator (eq. 14: ``delta = r + gamma Q'(s', mu'(s')) - Q(s, a)``)
and each ``compute_terms`` adapter turns it into the same ``LossTerms`` (critic loss, actor loss,
|delta| per sample), so the ``Learner`` steps all three the same way.

Why adapters rather than ``loss_module(batch)``: TD3 must skip the actor loss on delayed steps
(computing and discarding it wastes a third of the step), and the priorities of eq. 16 must be
``|delta|`` for every algorithm, whereas TorchRL's DDPG/TD3 write ``delta^2`` (TD3's
``value_loss`` writes none at all).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.data import TensorSpec
from torchrl.objectives import DDPGLoss, LossModule, SACLoss, TD3Loss, ValueEstimators

from buv.algorithms.config import ALGORITHMS, AlgoConfig


@dataclass
class LossTerms:
    """One gradient step's losses, as the ``Learner`` consumes them."""

    critic: torch.Tensor  # scalar: critic regression loss (eq. 15), summed over twin critics
    actor: torch.Tensor | None  # scalar, or None when the actor is not updated this step (TD3)
    td_error: torch.Tensor  # [B], detached, >= 0: |delta_t| of eq. 16 (max over twin critics)
    q_mean: torch.Tensor | None = None  # scalar, detached: mean predicted Q(s, a), if known
    alpha: torch.Tensor | None = None  # SAC: scalar entropy-temperature loss
    extra: dict[str, torch.Tensor] | None = None  # detached scalar metrics specific to the algo


def _spec_for_loss(action_spec: TensorSpec | None):
    from buv.models.factory import unbatched_action_spec

    return None if action_spec is None else unbatched_action_spec(action_spec)


def _build_ddpg(cfg: AlgoConfig, actor, critic, action_spec) -> DDPGLoss:
    # delay_actor: Algorithm 1 keeps a target actor mu' (line 3) for a_{t+1} in eq. 14.
    return DDPGLoss(actor, critic, loss_function=cfg.loss_function, delay_actor=True,
                    delay_value=True)


def _build_td3(cfg: AlgoConfig, actor, critic, action_spec) -> TD3Loss:
    if action_spec is None:
        raise ValueError("TD3 needs the action spec (target-policy smoothing is clamped to it)")
    return TD3Loss(actor, critic, action_spec=_spec_for_loss(action_spec),
                   num_qvalue_nets=cfg.num_qvalue_nets, policy_noise=cfg.policy_noise,
                   noise_clip=cfg.noise_clip, loss_function=cfg.loss_function,
                   delay_actor=True, delay_qvalue=True)


def _build_sac(cfg: AlgoConfig, actor, critic, action_spec) -> SACLoss:
    target_entropy = "auto" if cfg.target_entropy is None else float(cfg.target_entropy)
    return SACLoss(actor, critic, num_qvalue_nets=cfg.num_qvalue_nets,
                   loss_function=cfg.loss_function, alpha_init=cfg.alpha_init,
                   fixed_alpha=cfg.fixed_alpha, target_entropy=target_entropy,
                   action_spec=_spec_for_loss(action_spec), delay_qvalue=True)


def _terms_ddpg(loss: DDPGLoss, batch: TensorDictBase, update_actor: bool) -> LossTerms:
    critic, meta = loss.loss_value(batch)
    actor = loss.loss_actor(batch)[0] if update_actor else None
    pred = meta["pred_value"]
    return LossTerms(critic=critic, actor=actor, q_mean=pred.mean().detach(),
                     td_error=(pred - meta["target_value"]).abs().detach())


def _terms_td3(loss: TD3Loss, batch: TensorDictBase, update_actor: bool) -> LossTerms:
    critic, meta = loss.value_loss(batch)
    actor = loss.actor_loss(batch)[0] if update_actor else None
    pred = meta["pred_value"]  # [num_qvalue_nets, B]
    td = (pred - meta["target_value"]).abs().amax(0)
    return LossTerms(critic=critic, actor=actor, q_mean=pred.mean().detach(),
                     td_error=td.detach())


def _terms_sac(loss: SACLoss, batch: TensorDictBase, update_actor: bool) -> LossTerms:
    out = loss(batch)  # writes |delta| (max over the twin critics) to batch["td_error"]
    return LossTerms(critic=out["loss_qvalue"], actor=out["loss_actor"],
                     alpha=out["loss_alpha"], td_error=batch.get("td_error").detach(),
                     extra={"alpha": out["alpha"].detach(),
                            "entropy": out["entropy"].detach()})


@dataclass(frozen=True)
class LossEntry:
    """A registry entry: how to build the TorchRL loss and how to read its terms."""

    build: Callable[[AlgoConfig, TensorDictModule, TensorDictModule, TensorSpec | None],
                    LossModule]
    compute_terms: Callable[[LossModule, TensorDictBase, bool], LossTerms]
    actor_params: str  # attribute of the loss holding the trained actor's parameters
    critic_params: str  # attribute of the loss holding the trained critic(s)' parameters


LOSSES: dict[str, LossEntry] = {
    "ddpg": LossEntry(_build_ddpg, _terms_ddpg, "actor_network_params", "value_network_params"),
    "td3": LossEntry(_build_td3, _terms_td3, "actor_network_params", "qvalue_network_params"),
    "sac": LossEntry(_build_sac, _terms_sac, "actor_network_params", "qvalue_network_params"),
}
assert tuple(LOSSES) == ALGORITHMS


def make_loss(cfg: AlgoConfig, actor: TensorDictModule, critic: TensorDictModule,
              action_spec: TensorSpec | None = None) -> LossModule:
    """The TorchRL loss of ``cfg.name`` over ``actor`` / ``critic`` (Fig. 4 nets), with a TD(0)
    value estimator at ``cfg.gamma`` (eq. 14). TD3/SAC replicate ``critic`` into
    ``cfg.num_qvalue_nets`` independently initialised Q-networks."""
    entry = LOSSES[cfg.name]
    loss = entry.build(cfg, actor, critic, action_spec)
    loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.gamma)
    return loss


__all__ = ["LOSSES", "LossEntry", "LossTerms", "make_loss"]
