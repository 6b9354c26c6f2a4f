"""CrossQ (Bhatt et al., "CrossQ: Batch Normalization in Deep Reinforcement Learning for Greater
Sample Efficiency and Simplicity"): SAC without target networks, whose critics are
batch-normalised and evaluate the current and the next state-action batches in one joint forward
pass (so both share the batch statistics), over TorchRL's ``CrossQLoss``.

No target networks: ``target_update`` has nothing to move and is skipped. The batch-normalised
critic is ``buv.models``' generic ``batch_norm`` option of ``make_critic``.
"""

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
    from torchrl.objectives import CrossQLoss


@dataclass
class CrossQConfig(EntropyConfig):
    """CrossQ (Hydra: ``algo=crossq``): the shared maximum-entropy knobs only."""

    name: str = "crossq"


def build_loss(cfg: CrossQConfig, actor, critic, action_spec) -> CrossQLoss:
    from torchrl.objectives import CrossQLoss  # here: buv.config reads the registry without torch

    return CrossQLoss(actor, critic, **entropy_loss_kwargs(cfg, action_spec))


ALGORITHM = Algorithm("crossq", CrossQConfig, build_loss, entropy_terms, entropy_groups,
                      stochastic=True, critic_batch_norm=True, target_networks=False,
                      label="CrossQ")
