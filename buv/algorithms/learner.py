"""``Learner``: one gradient step of DDPG, TD3 or SAC on a replay batch (Algorithm 1, lines 16-29).

The step is the same for the three algorithms, only the loss differs (``buv.algorithms.losses``):
critic regression on the TD error (eqs. 14-15), the deterministic policy gradient / SAC actor
loss, SAC's temperature loss; one summed ``backward()`` (each loss only reaches its own network:
the actor loss sees detached critic parameters and the critic targets are computed without
gradient), Adam per network, then the target networks (eq. 19), and ``batch["td_error"] = |delta|``
for the priorities of eq. 16.

TD3's delayed policy update: the actor loss, the actor step and the actor's target update happen
on every ``policy_delay``-th update only. SAC tunes its temperature with its own Adam.

Our extension, not the paper's: an optional auxiliary behaviour-cloning term
``aux_weight * ||pi(s) - a_pid||^2`` averaged over the samples whose executed action was the PID's
(``supervised`` True). The paper's supervision is *indirect* -- PID actions only enter through the
replay buffer and the critic -- so this is off by default (``aux_weight=0``).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from buv.algorithms.config import AlgoConfig, TargetUpdateConfig
from buv.algorithms.losses import LOSSES, make_loss
from buv.algorithms.target_update import PeriodicSoftUpdate, make_target_updater

_NAN = float("nan")


def _adam(params: list[torch.Tensor], lr: float) -> torch.optim.Adam:
    """Adam with the fused kernel (3x faster than the per-tensor loop on CPU for these nets;
    the update rule is the same)."""
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, ValueError):  # a device without the fused kernel
        return torch.optim.Adam(params, lr=lr)


class Learner:
    """Owns the loss module, its target networks, the optimizers and the update counters.

    Args:
        algo_cfg: which algorithm and its hyper-parameters (validated).
        target_cfg: how the targets follow (eq. 19 or plain soft updates; validated).
        actor: ``buv.models.make_actor(algo_cfg.name, ...)``; its parameters are trained in place,
            so the same module can keep acting in the collector.
        critic: ``buv.models.make_critic(...)`` (replicated for TD3/SAC by the loss).
        action_spec: the env's action spec (batched or not), for TD3's clamp and SAC's entropy.
        aux_weight: weight of our auxiliary PID-imitation term (see the module docstring); 0 = off,
            as in the paper.
    """

    def __init__(self, algo_cfg: AlgoConfig, target_cfg: TargetUpdateConfig,
                 actor: TensorDictModule, critic: TensorDictModule,
                 action_spec: TensorSpec | None = None, aux_weight: float = 0.0):
        self.algo_cfg, self.target_cfg = algo_cfg, target_cfg
        self.actor = actor
        self.aux_weight = float(aux_weight)
        self._entry = LOSSES[algo_cfg.name]
        self.loss_module = make_loss(algo_cfg, actor, critic, action_spec)
        self.target_updater = make_target_updater(target_cfg, self.loss_module)
        self.policy_delay = algo_cfg.policy_delay if algo_cfg.name == "td3" else 1
        self.max_grad_norm = algo_cfg.max_grad_norm

        lm = self.loss_module
        self.params = {
            "actor": list(getattr(lm, self._entry.actor_params).values(True, True)),
            "critic": list(getattr(lm, self._entry.critic_params).values(True, True)),
        }
        self.optimizers: dict[str, torch.optim.Optimizer] = {
            "actor": _adam(self.params["actor"], algo_cfg.actor_lr),
            "critic": _adam(self.params["critic"], algo_cfg.critic_lr),
        }
        if algo_cfg.name == "sac" and not algo_cfg.fixed_alpha:
            self.optimizers["alpha"] = _adam([lm.log_alpha], algo_cfg.alpha_lr)
        self.num_updates = 0  # learner updates done (critic steps)
        self.num_actor_updates = 0  # actor steps done (fewer than num_updates for TD3)
        device = self.params["critic"][0].device
        self._last_actor_loss = torch.full((), _NAN, device=device)

    # --- the step ---------------------------------------------------------------------------
    def update(self, batch: TensorDictBase) -> TensorDict:
        """One gradient step on ``batch`` (a replay sample, batch [B]).

        Writes ``batch["td_error"]`` = |delta| [B] (detached, >= 0; max over twin critics) for
        ``rb.update_tensordict_priority(batch)``. Returns detached scalar metrics: ``loss_critic``,
        ``loss_actor`` (the last actor loss computed: NaN before TD3's first actor step),
        ``actor_updated``, ``td_error_mean``, plus ``q_mean`` (DDPG/TD3), ``loss_alpha``,
        ``alpha``, ``entropy`` (SAC), ``loss_aux`` (if aux_weight > 0) and ``grad_norm_*`` (if
        clipping). No host synchronisation (no ``.item()``).
        """
        self.num_updates += 1
        update_actor = self.num_updates % self.policy_delay == 0
        terms = self._entry.compute_terms(self.loss_module, batch, update_actor)

        metrics: dict[str, torch.Tensor] = {"loss_critic": terms.critic.detach()}
        total = terms.critic
        if terms.actor is not None:
            total = total + terms.actor
            self._last_actor_loss = terms.actor.detach()
            if self.aux_weight > 0:
                aux = self.aux_loss(batch)
                total = total + self.aux_weight * aux
                metrics["loss_aux"] = aux.detach()
        elif self.aux_weight > 0:
            metrics["loss_aux"] = torch.full_like(metrics["loss_critic"], _NAN)
        if terms.alpha is not None:
            total = total + terms.alpha
            metrics["loss_alpha"] = terms.alpha.detach()

        for opt in self.optimizers.values():
            opt.zero_grad(set_to_none=True)
        total.backward()
        stepped = ["critic", "actor"] if update_actor else ["critic"]
        if self.max_grad_norm is not None:
            metrics["grad_norm_actor"] = torch.full_like(metrics["loss_critic"], _NAN)
            for name in stepped:  # the norm before clipping
                metrics[f"grad_norm_{name}"] = torch.nn.utils.clip_grad_norm_(
                    self.params[name], self.max_grad_norm)
        for name in stepped:
            self.optimizers[name].step()
        if "alpha" in self.optimizers:
            self.optimizers["alpha"].step()
        if update_actor:
            self.num_actor_updates += 1
        self._step_targets(update_actor)

        batch.set("td_error", terms.td_error)
        metrics["loss_actor"] = self._last_actor_loss
        metrics["actor_updated"] = torch.tensor(update_actor, device=terms.td_error.device)
        metrics["td_error_mean"] = terms.td_error.mean()
        if terms.q_mean is not None:
            metrics["q_mean"] = terms.q_mean
        if terms.extra:
            metrics.update(terms.extra)
        return TensorDict(metrics, batch_size=[])

    def _step_targets(self, actor_updated: bool) -> None:
        """Eq. 19 (``PeriodicSoftUpdate``: the critic's counter ticks every update, the actor's on
        actor updates). Plain ``SoftUpdate`` moves every target on actor updates -- every update
        for DDPG/SAC, every ``policy_delay``-th for TD3, as in Fujimoto et al.'s TD3."""
        tu = self.target_updater
        if isinstance(tu, PeriodicSoftUpdate):
            tu.step(actor=actor_updated, critic=True)
        elif isinstance(tu, SoftUpdate) and actor_updated:
            tu.step()

    def aux_loss(self, batch: TensorDictBase) -> torch.Tensor:
        """Our extension: mean ``||pi(s) - a_pid||^2`` over the ``supervised`` samples (0 if none or
        if the batch has no ``supervised`` / ``pid_action``). ``pi(s)`` is the deterministic
        action (SAC: ``tanh(loc)``), the one evaluated and deployed."""
        supervised = batch.get("supervised", None)
        a_pid = batch.get("pid_action", None)
        if supervised is None or a_pid is None:
            return torch.zeros((), device=self._last_actor_loss.device)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            a = self.actor(batch.select(*self.actor.in_keys)).get("action")
        mask = supervised.reshape(*a.shape[:-1], 1).to(a.dtype)
        sq = (a - a_pid.detach()).pow(2).sum(-1, keepdim=True)
        return (mask * sq).sum() / mask.sum().clamp_min(1.0)

    # --- checkpointing ----------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Networks, target networks, SAC's log-alpha (all in the loss module), the optimizers,
        the target updater's counters and the update counters -- a deep copy, so that it is a
        snapshot (torch's ``state_dict``s return live references that later updates mutate)."""
        return copy.deepcopy({
            "algo": self.algo_cfg.name,
            "loss_module": self.loss_module.state_dict(),
            "optimizers": {k: opt.state_dict() for k, opt in self.optimizers.items()},
            "target_updater": self.target_updater.state_dict(),
            "num_updates": self.num_updates,
            "num_actor_updates": self.num_actor_updates,
            "last_actor_loss": self._last_actor_loss,
        })

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a ``state_dict()``. Optimizer states are copied (torch's
        ``Optimizer.load_state_dict`` would otherwise alias the tensors of ``state``)."""
        if state.get("algo", self.algo_cfg.name) != self.algo_cfg.name:
            raise ValueError(f"checkpoint is for algo {state['algo']!r}, this learner is "
                             f"{self.algo_cfg.name!r}")
        self.loss_module.load_state_dict(state["loss_module"])
        for k, opt in self.optimizers.items():
            opt.load_state_dict(copy.deepcopy(state["optimizers"][k]))
        self.target_updater.load_state_dict(state["target_updater"])
        self.num_updates = int(state["num_updates"])
        self.num_actor_updates = int(state["num_actor_updates"])
        self._last_actor_loss = state["last_actor_loss"].to(self._last_actor_loss.device,
                                                            copy=True)


__all__ = ["Learner"]
