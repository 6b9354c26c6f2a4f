"""Configuration schemas of the learning algorithms (Hydra groups ``algo`` and ``target_update``).

Plain dataclasses: usable without Hydra, checked by OmegaConf when they are, and validated by
``validate()``, which raises ``buv.validation.ConfigError`` naming the key and the allowed range. The defaults are
the fast configuration seen to learn on this plant, not the paper's preset (gamma
0.9, batch 32), which the training config carries as a named preset.
"""

from __future__ import annotations

from dataclasses import dataclass

from buv.validation import choice, integer, join, number, positive

ALGORITHMS = ("ddpg", "td3", "sac")  # the paper's DDPG and the two baselines of Fig. 7
LOSS_FUNCTIONS = ("l2", "smooth_l1", "l1")  # critic regression losses on the TD error
TARGET_UPDATE_KINDS = ("periodic", "soft")  # eq. 19 with FA/FQ, or TorchRL's SoftUpdate




@dataclass
class AlgoConfig:
    """Which actor-critic algorithm and its hyper-parameters (Hydra: ``algo.*``)."""

    name: str = "ddpg"  # one of ALGORITHMS; "ddpg" is the paper's (Algorithm 1)
    gamma: float = 0.95  # gamma, eqs. 8 and 14: discount per control step (paper: 0.9)
    actor_lr: float = 1e-3  # alpha_theta, Algorithm 1: Adam learning rate of the actor
    critic_lr: float = 1e-3  # alpha_W, Algorithm 1 / eq. 15: Adam learning rate of the critic(s)
    batch_size: int = 128  # T, Algorithm 1: transitions per gradient step (paper: 32)
    loss_function: str = "l2"  # critic loss on delta_t (eq. 14); l2 is eq. 15's squared error
    max_grad_norm: float | None = None  # ours: clip each net's gradient 2-norm; None = no clipping
    num_qvalue_nets: int = 2  # TD3/SAC: twin critics (min over them in the target); DDPG uses 1
    policy_delay: int = 2  # TD3: actor (and its target) updated every policy_delay updates
    policy_noise: float = 0.2  # TD3: std of the target-policy smoothing noise [action units]
    noise_clip: float = 0.5  # TD3: clip of that noise [action units]
    alpha_init: float = 1.0  # SAC: initial entropy temperature alpha
    alpha_lr: float = 1e-3  # SAC: Adam learning rate of log(alpha)
    fixed_alpha: bool = False  # SAC: keep alpha at alpha_init instead of tuning it
    target_entropy: float | None = None  # SAC: entropy target [nats]; None = -|a| = -2

    def validate(self, prefix: str = "algo") -> None:
        choice(join(prefix, "name"), self.name, ALGORITHMS)
        number(join(prefix, "gamma"), self.gamma, 0, 1, lo_open=True, unit="(eq. 8)")
        for name in ("actor_lr", "critic_lr", "alpha_lr", "alpha_init"):
            positive(join(prefix, name), getattr(self, name))
        for name in ("batch_size", "num_qvalue_nets", "policy_delay"):
            integer(join(prefix, name), getattr(self, name), 1)
        choice(join(prefix, "loss_function"), self.loss_function, LOSS_FUNCTIONS)
        positive(join(prefix, "max_grad_norm"), self.max_grad_norm, none=True)
        for name in ("policy_noise", "noise_clip"):
            number(join(prefix, name), getattr(self, name), lo=0)
        number(join(prefix, "target_entropy"), self.target_entropy, none=True)


@dataclass
class TargetUpdateConfig:
    """How the target networks follow the trained ones (Hydra: ``target_update.*``).

    ``periodic`` is eq. 19: the target actor is soft-updated every FA updates and the target
    critic(s) every FQ updates (the paper: "generally FQ < FA", so the critic's evaluation is
    fresher than the policy it judges). ``soft`` is TorchRL's ``SoftUpdate``, every update
    (Table I's methods without "target network asynchronous update").
    """

    kind: str = "periodic"  # one of TARGET_UPDATE_KINDS
    tau: float = 0.005  # tau, eq. 19: theta' <- tau theta + (1 - tau) theta'
    fa: int = 2  # FA, eq. 19: target-actor period [actor updates]
    fq: int = 1  # FQ, eq. 19: target-critic period [critic updates]

    def validate(self, prefix: str = "target_update") -> None:
        choice(join(prefix, "kind"), self.kind, TARGET_UPDATE_KINDS)
        number(join(prefix, "tau"), self.tau, 0, 1, lo_open=True, unit="(eq. 19)")
        for name in ("fa", "fq"):
            integer(join(prefix, name), getattr(self, name), 1)


__all__ = ["ALGORITHMS", "LOSS_FUNCTIONS", "TARGET_UPDATE_KINDS", "AlgoConfig",
           "TargetUpdateConfig"]
