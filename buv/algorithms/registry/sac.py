"""SAC (Haarnoja et al.), a baseline of Fig. 7: a TanhNormal actor, twin critics and a tuned
entropy temperature, over TorchRL's ``SACLoss`` (which writes ``|delta|``, max over the critics,
to ``td_error`` itself)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from buv.algorithms.base import (
    Algorithm,
    EntropyConfig,
    entropy_groups,
    entropy_loss_kwargs,
    entropy_terms,
)

if TYPE_CHECKING:
    from torchrl.objectives import SACLoss


@dataclass
class SACConfig(EntropyConfig):
    """SAC (Hydra: ``algo=sac``): the shared maximum-entropy knobs only."""

    name: str = "sac"


def build_loss(cfg: SACConfig, actor, critic, action_spec) -> SACLoss:
    from torchrl.objectives import SACLoss  # here: buv.config reads the registry without torch

    return SACLoss(actor, critic, **entropy_loss_kwargs(cfg, action_spec), delay_qvalue=True)


ALGORITHM = Algorithm("sac", SACConfig, build_loss, entropy_terms, entropy_groups,
                      stochastic=True)
