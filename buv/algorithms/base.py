"""The contract every algorithm of the registry fills: its config, its loss, its optimizers.

An algorithm is one module of ``buv.algorithms.registry`` that defines ``ALGORITHM``, an
``Algorithm`` entry (BenchMARL's pattern: a config dataclass plus what the trainer needs to know),
and one YAML in ``buv/conf/algo/``. The ``Learner`` and the model factory read the entry and never
branch on an algorithm's name:

- ``config``: the algorithm's config dataclass, a subclass of ``AlgoConfig`` (the shared fields);
  Hydra's ``algo`` group types each option with it.
- ``build_loss(cfg, actor, critic, action_spec)``: the TorchRL loss module over the Fig. 4 nets.
- ``compute_terms(loss, batch, update_actor)``: the step's ``LossTerms`` -- the scalar losses
  keyed by *term name* (``"critic"``, ``"actor"``, ``"alpha"``, ...) and ``|delta|`` per sample
  (eq. 16's priorities).
- ``optimizer_groups(cfg, loss)``: one ``OptimizerGroup`` (parameters, learning rate) per term
  name, as in BenchMARL's optimizer loop; the ``Learner`` sums the terms computed this step, runs
  one ``backward()`` and steps the optimizers of those terms.
- capability flags: ``stochastic`` (a TanhNormal actor rather than a deterministic one),
  ``critic_batch_norm`` (batch-normalised critics), ``target_networks`` (whether the loss keeps
  target networks for eq. 19 to update) and ``policy_delay(cfg)`` (actor updates every k-th
  learner update).

The term names ``"critic"`` and ``"actor"`` are common to every entry: the loop logs
``loss_critic`` / ``loss_actor`` for all of them, and our auxiliary imitation term joins the
actor's.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from buv.algorithms.config import LOSS_FUNCTIONS, AlgoConfig, EntropyConfig
from buv.validation import check, join

if TYPE_CHECKING:  # the registry is read without torch (buv.config); a loss is built with it
    import torch
    from tensordict import TensorDictBase
    from tensordict.nn import TensorDictModule
    from torchrl.data import TensorSpec
    from torchrl.objectives import LossModule

ACTOR, CRITIC = "actor", "critic"  # the term names every algorithm has
# m of an n-step transition (absent: 1): the TD target discounts its bootstrap by gamma^m. Under
# "next" because REDQ's loss keeps only "next" and the actor's keys of a batch.
STEPS_KEY = ("next", "steps_to_next_obs")


@dataclass
class LossTerms:
    """One gradient step's losses, as the ``Learner`` consumes them."""

    losses: dict[str, torch.Tensor]  # term name -> scalar loss, the terms computed this step
    td_error: torch.Tensor  # [B], detached, >= 0: |delta_t| of eq. 16 (max over the critics)
    q_mean: torch.Tensor | None = None  # scalar, detached: mean predicted Q(s, a), if known
    extra: dict[str, torch.Tensor] | None = None  # detached scalar metrics specific to the algo


@dataclass(frozen=True)
class OptimizerGroup:
    """The parameters one loss term trains and their Adam learning rate."""

    params: list[torch.Tensor]
    lr: float
    clip: bool = True  # subject to ``algo.max_grad_norm`` (a network's weights, not a temperature)


def params_of(loss: LossModule, attr: str) -> list[torch.Tensor]:
    """The trainable tensors of a TorchRL loss's functional parameter set (``actor_network_params``,
    ``qvalue_network_params``, ...): buffers such as batch-norm statistics are left out."""
    return [p for p in getattr(loss, attr).values(True, True) if p.requires_grad]


def _one(cfg: AlgoConfig) -> int:
    return 1


@dataclass(frozen=True)
class Algorithm:
    """A registry entry: everything the trainer needs to know about one algorithm."""

    name: str
    config: type[AlgoConfig]
    build_loss: Callable[[AlgoConfig, TensorDictModule, TensorDictModule, TensorSpec | None],
                         LossModule]
    compute_terms: Callable[[LossModule, TensorDictBase, bool], LossTerms]
    optimizer_groups: Callable[[AlgoConfig, LossModule], Mapping[str, OptimizerGroup]]
    stochastic: bool = False  # the actor is a TanhNormal ProbabilisticActor
    critic_batch_norm: bool = False  # the critics are batch-normalised (buv.models' option)
    target_networks: bool = True  # the loss keeps target networks (updated by eq. 19)
    policy_delay: Callable[[AlgoConfig], int] = _one  # actor updated every k-th learner update
    label: str = ""  # what a paper's figure calls it, where that is not the name in capitals

    @property
    def title(self) -> str:
        """The algorithm's name in figures and tables ("DDPG", "CrossQ")."""
        return self.label or self.name.upper()

    def make_loss(self, cfg: AlgoConfig, actor: TensorDictModule, critic: TensorDictModule,
                  action_spec: TensorSpec | None = None) -> LossModule:
        """The TorchRL loss over ``actor`` / ``critic`` with a TD(0) value estimator at
        ``cfg.gamma`` (eq. 14: ``delta = r + gamma Q'(s', a') - Q(s, a)``; ``gamma^m`` for an
        n-step transition that has ``STEPS_KEY``), its critic ensemble called as one batched
        forward where the critic offers one (``buv.algorithms.ensemble``). ``cfg`` is trusted: it
        was validated where it was built (``buv.config.load_config``, or ``check``)."""
        from torchrl.objectives import ValueEstimators

        from buv.algorithms.ensemble import batch_critic_calls

        loss = self.build_loss(cfg, actor, critic, action_spec)
        batch_critic_calls(loss)  # the critic ensemble as one batched forward, where it can be
        loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.gamma)
        loss.value_estimator.set_keys(steps_to_next_obs=STEPS_KEY)
        return loss

    def check(self, cfg: AlgoConfig, prefix: str = "algo") -> None:
        """``cfg`` is this algorithm's config (its dataclass, its name) and valid."""
        key = join(prefix, "name")
        check(key, cfg.name, isinstance(cfg, self.config) and cfg.name == self.name,
              f"the algorithm whose config this is, a {type(cfg).__name__} (choose the algorithm "
              f"with algo={self.name}, which brings its {self.config.__name__})")
        cfg.validate(prefix)

    # --- the networks this algorithm needs, from buv.models' generic options ----------------
    def make_actor(self, model_cfg=None, action_spec: TensorSpec | None = None,
                   device: torch.device | str = "cpu") -> TensorDictModule:
        from buv.models import make_actor

        return make_actor(model_cfg, action_spec, device, stochastic=self.stochastic)

    def make_critic(self, model_cfg=None, device: torch.device | str = "cpu") -> TensorDictModule:
        from buv.models import make_critic

        return make_critic(model_cfg, device, batch_norm=self.critic_batch_norm)


def loss_action_spec(action_spec: TensorSpec | None):
    """The per-vehicle action spec the TorchRL losses want (see ``unbatched_action_spec``)."""
    from buv.models import unbatched_action_spec

    return None if action_spec is None else unbatched_action_spec(action_spec)


def entropy_loss_kwargs(cfg: EntropyConfig, action_spec: TensorSpec | None) -> dict:
    """The arguments TorchRL's maximum-entropy losses (``SACLoss``, ``CrossQLoss``, ``REDQLoss``)
    take from the shared ``EntropyConfig``: the critic ensemble, the critic loss, the temperature
    and the per-vehicle action spec."""
    return {"num_qvalue_nets": cfg.num_qvalue_nets, "loss_function": cfg.loss_function,
            "alpha_init": cfg.alpha_init, "fixed_alpha": cfg.fixed_alpha,
            "target_entropy": cfg.target_entropy_arg, "action_spec": loss_action_spec(action_spec)}


def entropy_terms(loss: LossModule, batch: TensorDictBase, update_actor: bool = True) -> LossTerms:
    """The terms of a maximum-entropy loss whose ``forward`` returns ``loss_qvalue``,
    ``loss_actor``, ``loss_alpha``, ``alpha``, ``entropy`` and writes ``|delta|`` to
    ``batch["td_error"]`` (no policy delay: ``update_actor`` is always True)."""
    out = loss(batch)
    return LossTerms(losses={CRITIC: out["loss_qvalue"], ACTOR: out["loss_actor"],
                             "alpha": out["loss_alpha"]},
                     td_error=batch.get("td_error").detach(),
                     extra={"alpha": out["alpha"].detach(), "entropy": out["entropy"].detach()})


def entropy_groups(cfg: EntropyConfig, loss: LossModule) -> dict[str, OptimizerGroup]:
    """Actor, critics and (unless ``fixed_alpha``) the temperature log(alpha)."""
    groups = {ACTOR: OptimizerGroup(params_of(loss, "actor_network_params"), cfg.actor_lr),
              CRITIC: OptimizerGroup(params_of(loss, "qvalue_network_params"), cfg.critic_lr)}
    if not cfg.fixed_alpha:
        groups["alpha"] = OptimizerGroup([loss.log_alpha], cfg.alpha_lr, clip=False)
    return groups


__all__ = ["ACTOR", "CRITIC", "LOSS_FUNCTIONS", "AlgoConfig", "Algorithm", "EntropyConfig",
           "LossTerms", "OptimizerGroup", "entropy_groups", "entropy_loss_kwargs", "entropy_terms",
           "loss_action_spec",
           "params_of"]
