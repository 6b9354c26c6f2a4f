"""``Learner``: one gradient step of any registered algorithm on a replay batch (Algorithm 1,
lines 16-29).

The step is the same for every algorithm; what differs is read from its registry entry
(``buv.algorithms.base.Algorithm``): the loss terms computed (critic regression on the TD error,
eqs. 14-15; the actor loss; a temperature loss, ...), one summed ``backward()`` (each term only
reaches its own parameters: the actor loss sees detached critic parameters and the critic targets
are computed without gradient), one Adam per term's optimizer group, stepped when its term was
computed, then the target networks (eq. 19), and ``batch["td_error"] = |delta|`` for the
priorities of eq. 16.

A policy delay (the entry's ``policy_delay``): the actor's term, its step and its target update
happen on every ``policy_delay``-th update only.

Our extension, not the paper's: an optional auxiliary behaviour-cloning term
``aux_weight * ||pi(s) - a_pid||^2`` averaged over the samples whose executed action was the PID's
(``supervised`` True), added to the actor's term. The paper's supervision is *indirect* -- PID
actions only enter through the replay buffer and the critic -- so this is off by default
(``aux_weight=0``).

Also ours: ``algo.lr_schedule`` decays every optimizer's learning rate from its configured value
at the first update to ``lr_final`` times it at update ``total_updates`` (linearly or along a half
cosine). The rate is a function of the update count alone, so a resumed run follows the same
schedule without a scheduler's state.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from buv.algorithms.base import ACTOR, CRITIC, AlgoConfig
from buv.algorithms.registry import get_algorithm
from buv.algorithms.target_update import (
    PeriodicSoftUpdate,
    TargetUpdateConfig,
    make_target_updater,
)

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
        algo_cfg: the config of a registered algorithm (its ``name`` picks the entry), validated
            where it was built (``buv.config.load_config``).
        target_cfg: how the targets follow (eq. 19 or plain soft updates). Unused by an
            algorithm without target networks.
        actor: the entry's ``make_actor(...)``; its parameters are trained in place, so the same
            module can keep acting in the collector.
        critic: the entry's ``make_critic(...)`` (replicated into an ensemble by the loss).
        action_spec: the env's action spec (batched or not), for the losses that clamp actions or
            derive a target entropy from it.
        aux_weight: weight of our auxiliary PID-imitation term (see the module docstring); 0 = off,
            as in the paper.
        total_updates: the updates the run will make: the horizon of ``algo_cfg.lr_schedule``
            (needed unless it is ``constant``).
    """

    def __init__(self, algo_cfg: AlgoConfig, target_cfg: TargetUpdateConfig,
                 actor: TensorDictModule, critic: TensorDictModule,
                 action_spec: TensorSpec | None = None, aux_weight: float = 0.0,
                 total_updates: int | None = None):
        self.algorithm = get_algorithm(algo_cfg.name)
        self.algo_cfg, self.target_cfg = algo_cfg, target_cfg
        self.actor = actor
        self.aux_weight = float(aux_weight)
        self.loss_module = self.algorithm.make_loss(algo_cfg, actor, critic, action_spec)
        self.target_updater = (make_target_updater(target_cfg, self.loss_module)
                               if self.algorithm.target_networks else None)
        self.policy_delay = self.algorithm.policy_delay(algo_cfg)
        self.max_grad_norm = algo_cfg.max_grad_norm

        groups = self.algorithm.optimizer_groups(algo_cfg, self.loss_module)  # term -> group
        self.params = {term: g.params for term, g in groups.items()}
        self.clipped = tuple(term for term, g in groups.items() if g.clip)
        self.optimizers: dict[str, torch.optim.Optimizer] = {
            term: _adam(g.params, g.lr) for term, g in groups.items()}
        self.base_lrs = {term: g.lr for term, g in groups.items()}
        if algo_cfg.lr_schedule != "constant" and (total_updates is None or total_updates < 1):
            raise ValueError(f"algo.lr_schedule={algo_cfg.lr_schedule!r} needs the run's "
                             f"total_updates (>= 1), got {total_updates!r}")
        self.total_updates = total_updates
        self.num_updates = 0  # learner updates done (critic steps)
        self.num_actor_updates = 0  # actor steps done (fewer than num_updates with a policy delay)
        device = self.params[CRITIC][0].device
        self._last_actor_loss = torch.full((), _NAN, device=device)

    # --- the step ---------------------------------------------------------------------------
    def update(self, batch: TensorDictBase) -> TensorDict:
        """One gradient step on ``batch`` (a replay sample, batch [B]).

        Writes ``batch["td_error"]`` = |delta| [B] (detached, >= 0; max over the critics) for
        ``rb.update_tensordict_priority(batch)``. Returns detached scalar metrics: ``loss_<term>``
        for each of the entry's terms (``loss_actor`` is the last actor loss computed: NaN before
        the first actor step), ``actor_updated``, ``td_error_mean``, plus ``q_mean`` and the
        entry's extras where it gives them, ``loss_aux`` (if aux_weight > 0) and
        ``grad_norm_<term>`` (if clipping). No host synchronisation (no ``.item()``).
        """
        self.num_updates += 1
        if self.algo_cfg.lr_schedule != "constant":
            self._set_learning_rates()
        update_actor = self.num_updates % self.policy_delay == 0
        terms = self.algorithm.compute_terms(self.loss_module, batch, update_actor)
        losses = terms.losses

        metrics: dict[str, torch.Tensor] = {f"loss_{k}": v.detach() for k, v in losses.items()}
        total = sum(losses.values())
        actor_loss = losses.get(ACTOR)
        if actor_loss is not None:
            self._last_actor_loss = metrics["loss_actor"]
            if self.aux_weight > 0:
                aux = self.aux_loss(batch)
                total = total + self.aux_weight * aux
                metrics["loss_aux"] = aux.detach()
        elif self.aux_weight > 0:
            metrics["loss_aux"] = torch.full_like(metrics["loss_critic"], _NAN)

        for opt in self.optimizers.values():
            opt.zero_grad(set_to_none=True)
        total.backward()
        stepped = [term for term in self.optimizers if term in losses]
        if self.max_grad_norm is not None:
            for term in self.clipped:  # the norm before clipping; NaN when not stepped
                metrics[f"grad_norm_{term}"] = (
                    torch.nn.utils.clip_grad_norm_(self.params[term], self.max_grad_norm)
                    if term in losses else torch.full_like(metrics["loss_critic"], _NAN))
        for term in stepped:
            self.optimizers[term].step()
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

    def _set_learning_rates(self) -> None:
        """Each rate at this update (1-based) of a linear or cosine schedule: the configured one at
        the first, ``lr_final`` times it at ``total_updates`` and after."""
        cfg = self.algo_cfg
        p = min(1.0, (self.num_updates - 1) / max(1, self.total_updates - 1))
        shape = p if cfg.lr_schedule == "linear" else (1 - math.cos(math.pi * p)) / 2
        factor = 1.0 - (1.0 - cfg.lr_final) * shape
        for term, opt in self.optimizers.items():
            for group in opt.param_groups:
                group["lr"] = self.base_lrs[term] * factor

    def _step_targets(self, actor_updated: bool) -> None:
        """Eq. 19 (``PeriodicSoftUpdate``: the critic's counter ticks every update, the actor's on
        actor updates). Plain ``SoftUpdate`` moves every target on actor updates -- every update,
        or every ``policy_delay``-th with a policy delay, as Fujimoto et al. do."""
        tu = self.target_updater
        if isinstance(tu, PeriodicSoftUpdate):
            tu.step(actor=actor_updated, critic=True)
        elif isinstance(tu, SoftUpdate) and actor_updated:
            tu.step()

    def aux_loss(self, batch: TensorDictBase) -> torch.Tensor:
        """Our extension: mean ``||pi(s) - a_pid||^2`` over the ``supervised`` samples (0 if none or
        if the batch has no ``supervised`` / ``pid_action``). ``pi(s)`` is the deterministic
        action (a stochastic actor's ``tanh(loc)``), the one evaluated and deployed."""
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
        """Networks, target networks, a temperature log-alpha (all in the loss module), the optimizers,
        the target updater's counters and the update counters -- a deep copy, so that it is a
        snapshot (torch's ``state_dict``s return live references that later updates mutate)."""
        return copy.deepcopy({
            "algo": self.algo_cfg.name,
            "loss_module": self.loss_module.state_dict(),
            "optimizers": {k: opt.state_dict() for k, opt in self.optimizers.items()},
            "target_updater": (None if self.target_updater is None
                               else self.target_updater.state_dict()),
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
        if self.target_updater is not None:
            self.target_updater.load_state_dict(state["target_updater"])
        self.num_updates = int(state["num_updates"])
        self.num_actor_updates = int(state["num_actor_updates"])
        self._last_actor_loss = state["last_actor_loss"].to(self._last_actor_loss.device,
                                                            copy=True)


__all__ = ["Learner"]
