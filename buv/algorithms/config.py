"""The algorithms' part of the training schema, apart from the losses so that ``buv.config`` (and
with it Hydra's composition, its errors and its tab completion) is built without torch: the fields
every algorithm shares (``AlgoConfig``; each registry module's config extends it), those of the
maximum-entropy ones (``EntropyConfig``) and eq. 19's target updates (``TargetUpdateConfig``)."""

from __future__ import annotations

from dataclasses import dataclass

from buv.validation import choice, integer, join, number, positive

LOSS_FUNCTIONS = ("l2", "smooth_l1", "l1")  # critic regression losses on the TD error
LR_SCHEDULES = ("constant", "linear", "cosine")  # each learning rate over the run's updates
TARGET_UPDATE_KINDS = ("periodic", "soft")  # eq. 19 with FA/FQ, or TorchRL's SoftUpdate


@dataclass
class AlgoConfig:
    """What every actor-critic algorithm has (Hydra: ``algo.*``); each algorithm's config adds its
    own knobs. The defaults are the fast configuration seen to learn on this plant, not the paper's
    preset (gamma 0.9, batch 32), which ``buv/conf/experiment/paper.yaml`` carries."""

    name: str = ""  # the registry entry; each algorithm's config sets it (select with algo=<name>)
    gamma: float = 0.98  # gamma, eqs. 8 and 14: discount per control step (paper: 0.9); a longer horizon than 0.95 values reaching tolerance sooner
    actor_lr: float = 1e-3  # alpha_theta, Algorithm 1: Adam learning rate of the actor
    critic_lr: float = 1e-3  # alpha_W, Algorithm 1 / eq. 15: Adam learning rate of the critic(s)
    batch_size: int = 128  # T, Algorithm 1: transitions per gradient step (paper: 32)
    loss_function: str = "l2"  # critic loss on delta_t (eq. 14); l2 is eq. 15's squared error
    max_grad_norm: float | None = None  # ours: clip each net's gradient 2-norm; None = no clipping
    lr_schedule: str = "constant"  # ours: constant | linear | cosine decay of every optimizer's rate over the run's updates
    lr_final: float = 0.1  # linear/cosine: each rate at the run's last update, as a fraction of its initial one

    def validate(self, prefix: str = "algo") -> None:
        number(join(prefix, "gamma"), self.gamma, 0, 1, lo_open=True, unit="(eq. 8)")
        for name in ("actor_lr", "critic_lr"):
            positive(join(prefix, name), getattr(self, name))
        integer(join(prefix, "batch_size"), self.batch_size, 1)
        choice(join(prefix, "loss_function"), self.loss_function, LOSS_FUNCTIONS)
        positive(join(prefix, "max_grad_norm"), self.max_grad_norm, none=True)
        choice(join(prefix, "lr_schedule"), self.lr_schedule, LR_SCHEDULES)
        number(join(prefix, "lr_final"), self.lr_final, 0, 1, unit="(a fraction of the initial rate)")


@dataclass
class EntropyConfig(AlgoConfig):
    """The shared knobs of the maximum-entropy algorithms (a tuned temperature alpha)."""

    num_qvalue_nets: int = 2  # critics in the ensemble (min over them in the target)
    alpha_init: float = 1.0  # initial entropy temperature alpha
    alpha_lr: float = 1e-3  # Adam learning rate of log(alpha)
    fixed_alpha: bool = False  # keep alpha at alpha_init instead of tuning it
    target_entropy: float | None = None  # entropy target [nats]; None = -|a| = -2

    def validate(self, prefix: str = "algo") -> None:
        super().validate(prefix)
        for name in ("alpha_lr", "alpha_init"):
            positive(join(prefix, name), getattr(self, name))
        integer(join(prefix, "num_qvalue_nets"), self.num_qvalue_nets, 1)
        number(join(prefix, "target_entropy"), self.target_entropy, none=True)

    @property
    def target_entropy_arg(self) -> float | str:
        """TorchRL's ``target_entropy`` argument: ``"auto"`` (-|a|) when unset."""
        return "auto" if self.target_entropy is None else float(self.target_entropy)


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


__all__ = ["LOSS_FUNCTIONS", "LR_SCHEDULES", "TARGET_UPDATE_KINDS", "AlgoConfig", "EntropyConfig",
           "TargetUpdateConfig"]
