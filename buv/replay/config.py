"""The replay buffer's part of the training schema (``ReplayConfig``), apart from the buffers so
that ``buv.config`` is built without torch."""

from __future__ import annotations

from dataclasses import dataclass

from buv.validation import choice, integer, join, number, positive

REPLAY_KINDS = ("prioritized", "uniform")


@dataclass
class ReplayConfig:
    """The replay buffer (Hydra: ``replay.*``)."""

    kind: str = "prioritized"  # one of REPLAY_KINDS; Table I "prioritized experience replay"
    size: int = 100_000  # |D| [transitions] (paper: 10,000; the prototype learned with 1e5)
    alpha: float = 0.6  # PER exponent: P(i) ~ (e_i + eps)^alpha; 0 = uniform (Schaul et al.)
    beta: float = 0.4  # PER importance-sampling exponent: w_i ~ (N P(i))^-beta; 1 = unbiased
    eps: float = 1e-6  # PER: added to e_i so that no transition has zero probability
    n_steps: int = 1  # n of n-step returns stored in D (1 = eq. 14's one-step TD target, the paper's; make train's 3: buv/conf/config.yaml). 1 here so that a config or checkpoint written before n-step returns existed reads as what it trained

    def validate(self, prefix: str = "replay") -> None:
        choice(join(prefix, "kind"), self.kind, REPLAY_KINDS)
        integer(join(prefix, "size"), self.size, 1)
        number(join(prefix, "alpha"), self.alpha, lo=0)
        number(join(prefix, "beta"), self.beta, 0, 1)
        positive(join(prefix, "eps"), self.eps)
        integer(join(prefix, "n_steps"), self.n_steps, 1)


__all__ = ["REPLAY_KINDS", "ReplayConfig"]
