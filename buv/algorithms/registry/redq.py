"""REDQ (Chen et al., "Randomized Ensembled Double Q-Learning: Learning Fast Without a Model"):
SAC with an ensemble of ``num_qvalue_nets`` critics whose target is the min over a random subset
of ``sub_sample_len`` of them, over TorchRL's ``REDQLoss``.

REDQ's point is a high update-to-data ratio (the paper's G = 20), which is ``collector.utd_ratio``
here, not an algorithm knob. ``REDQLoss`` writes ``delta^2`` (max over the ensemble) to
``td_error``; the adapter turns it into eq. 16's ``|delta|``. The random subset is drawn from
torch's global generator, which ``python -m buv.train`` seeds from the run's seed.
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
from buv.validation import integer, join, number, positive

if TYPE_CHECKING:
    from torchrl.objectives import REDQLoss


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


def compute_terms(loss: REDQLoss, batch, update_actor: bool) -> LossTerms:
    out = loss(batch)  # writes delta^2, max over the ensemble, to batch["td_error"]
    return LossTerms(losses={CRITIC: out["loss_qvalue"], ACTOR: out["loss_actor"],
                             "alpha": out["loss_alpha"]},
                     td_error=batch.get("td_error").detach().sqrt(),
                     extra={"alpha": out["alpha"].detach(), "entropy": out["entropy"].detach()})


ALGORITHM = Algorithm("redq", REDQConfig, build_loss, compute_terms, entropy_groups,
                      stochastic=True)
