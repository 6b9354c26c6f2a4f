"""SAC (Haarnoja et al.), a baseline of Fig. 7: a TanhNormal actor, twin critics and a tuned
entropy temperature, over TorchRL's ``SACLoss`` (which writes ``|delta|``, max over the critics,
to ``td_error`` itself)."""

from __future__ import annotations

from dataclasses import dataclass

from torchrl.objectives import SACLoss

from buv.algorithms.base import (
    Algorithm,
    EntropyConfig,
    entropy_groups,
    entropy_terms,
    loss_action_spec,
)


@dataclass
class SACConfig(EntropyConfig):
    """SAC (Hydra: ``algo=sac``): the shared maximum-entropy knobs only."""

    name: str = "sac"


def build_loss(cfg: SACConfig, actor, critic, action_spec) -> SACLoss:
    return SACLoss(actor, critic, num_qvalue_nets=cfg.num_qvalue_nets,
                   loss_function=cfg.loss_function, alpha_init=cfg.alpha_init,
                   fixed_alpha=cfg.fixed_alpha, target_entropy=cfg.target_entropy_arg,
                   action_spec=loss_action_spec(action_spec), delay_qvalue=True)


ALGORITHM = Algorithm("sac", SACConfig, build_loss, entropy_terms, entropy_groups,
                      stochastic=True)
