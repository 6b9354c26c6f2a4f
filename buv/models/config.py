"""The networks' part of the training schema (``ModelConfig``, Fig. 4's layer sizes), apart from
the networks so that ``buv.config`` is built without torch."""

from __future__ import annotations

from dataclasses import dataclass, field

from buv.validation import check, integer, join, number, positive


@dataclass
class ModelConfig:
    """Layer sizes of Fig. 4 (Hydra: ``model.*``). The defaults are the paper's exactly."""

    obs_dim: int = 6  # |s|, eq. 6: [D, dx, dy, dpsi, u, r_z]; a training config sets it from its env's observation
    action_dim: int = 2  # |a|: [f_1, f_2], the left and right fin frequencies, in [-1, 1]
    actor_hidden: list[int] = field(default_factory=lambda: [200, 200, 10])  # Fig. 4a hidden 1-3
    critic_embed: int = 200  # Fig. 4b hidden layers 0 (s) and 1 (a), summed, ReLU6
    critic_hidden: list[int] = field(default_factory=lambda: [200, 10])  # Fig. 4b hidden 2-3
    scale_mapping: str = "biased_softplus_1.0"  # stochastic actor (ours): std = softplus(x + b) + lb
    scale_lb: float = 1e-4  # stochastic actor (ours): lower bound on the pre-tanh std
    batch_norm_momentum: float = 0.01  # batch-normalised critic: running-statistics momentum
    # Ours, off by default (the paper gives no initialisation): the actor's output layer starts at
    # zero weights and bias, so the untrained actor outputs 0 on every state (stochastic: loc 0).
    # With a residual action space (env.residual) that makes the untrained policy the PID itself
    # rather than the PID plus a random correction. The layers before it keep PyTorch's default
    # initialisation and draw the same random numbers either way.
    zero_actor_output: bool = False

    def validate(self, prefix: str = "model") -> None:
        for name in ("obs_dim", "action_dim", "critic_embed"):
            integer(join(prefix, name), getattr(self, name), 1)
        for name in ("actor_hidden", "critic_hidden"):
            v = list(getattr(self, name))
            check(join(prefix, name), v, bool(v) and all(
                isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in v),
                  "a non-empty list of integers >= 1")
        positive(join(prefix, "scale_lb"), self.scale_lb)
        number(join(prefix, "batch_norm_momentum"), self.batch_norm_momentum, 0, 1, lo_open=True)
        check(join(prefix, "zero_actor_output"), self.zero_actor_output,
              isinstance(self.zero_actor_output, bool), "true or false")


__all__ = ["ModelConfig"]
