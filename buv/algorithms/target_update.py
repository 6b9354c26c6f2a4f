"""Target networks that follow the trained ones with different periods (eq. 19).

    theta' <- tau theta + (1 - tau) theta'   if mod(t_A, FA) = 0   (target actor)
    W'     <- tau W     + (1 - tau) W'       if mod(t_Q, FQ) = 0   (target critic(s))

The paper motivates FQ < FA by wanting the critic's evaluation to be fresher than the policy it
judges. ``t_A`` and ``t_Q`` count the updates of each trained network (one counter per network):
both advance on every learner update, except that with a policy delay ``t_A`` advances only on the
delayed actor updates, so the target actor moves every ``FA * policy_delay`` learner updates.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torchrl.objectives import LossModule, SoftUpdate

from buv.algorithms.base import ACTOR, CRITIC
from buv.algorithms.config import TARGET_UPDATE_KINDS, TargetUpdateConfig
from buv.validation import integer, number


def _group(source_name: str) -> str:
    """Which of eq. 19's two rules a loss module's parameter group follows."""
    return ACTOR if source_name.startswith("actor_network") else CRITIC


class PeriodicSoftUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate`` with eq. 19's per-network periods.

    ``step(actor=True, critic=True)`` counts one update of each network flagged and soft-updates
    the targets whose period has come round. With ``actor_period = critic_period = 1`` it is
    exactly ``SoftUpdate`` (same ``lerp_`` on the same tensors). The counters are plain state,
    returned by ``state_dict()`` so that a resumed run keeps its phase.

    Args:
        loss_module: a TorchRL loss with ``target_*_params`` (of the actor and the critic(s), or
            of the critics only: the actor rule is then a no-op).
        tau: eq. 19's tau in (0, 1].
        actor_period: FA >= 1. critic_period: FQ >= 1.
    """

    def __init__(self, loss_module: LossModule, *, tau: float, actor_period: int = 2,
                 critic_period: int = 1):
        integer("actor_period", actor_period, 1)
        integer("critic_period", critic_period, 1)
        number("tau", tau, 0, 1, lo_open=True, unit="(eq. 19)")
        super().__init__(loss_module, tau=tau)
        self.periods = {ACTOR: int(actor_period), CRITIC: int(critic_period)}
        self.steps = {ACTOR: 0, CRITIC: 0}  # t of eq. 19, per trained network
        self.num_updates = {ACTOR: 0, CRITIC: 0}  # soft updates done, per target network
        self.groups = frozenset(_group(k) for k in self._sources.keys())

    def due(self, group: str) -> bool:
        """Whether ``group``'s target is updated at the current count (mod(t, F) = 0)."""
        return self.steps[group] % self.periods[group] == 0

    def step(self, actor: bool = True, critic: bool = True) -> None:
        if not self.initialized:
            raise RuntimeError("PeriodicSoftUpdate must be initialized (init_()) before step()")
        ticked = [g for g, flag in ((ACTOR, actor), (CRITIC, critic)) if flag]
        for g in ticked:
            self.steps[g] += 1
        due = {g for g in ticked if g in self.groups and self.due(g)}
        if not due:
            return
        for g in due:
            torch._foreach_lerp_(*self._leaves(g), 1 - self.eps)
            self.num_updates[g] += 1

    def _leaves(self, group: str) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """(targets, sources) of ``group`` as flat tensor lists, for one ``_foreach_lerp_``
        instead of a TensorDict ``lerp_`` per parameter group. The tensors are the loss module's
        own (updated in place by the optimizers and ``load_state_dict``), so the lists are built
        once."""
        cache = self.__dict__.setdefault("_leaf_cache", {})
        if group not in cache:
            dst, src = [], []
            for key, param in self._sources.items():
                if _group(key) == group:
                    target = self._targets.get(f"target_{key}")
                    keys = list(param.keys(True, True))
                    src += [param.get(k).data for k in keys]
                    dst += [target.get(k).data for k in keys]
            cache[group] = (dst, src)
        return cache[group]

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state.update(periods=dict(self.periods), steps=dict(self.steps),
                     num_updates=dict(self.num_updates))
        return state

    def load_state_dict(self, state_dict: Mapping[str, Any]) -> None:
        super().load_state_dict(state_dict)
        if state_dict.get("periods", self.periods) != self.periods:
            raise ValueError(f"checkpoint has target periods {state_dict['periods']}, this "
                             f"updater {self.periods}")
        self.steps = dict(state_dict.get("steps", self.steps))
        self.num_updates = dict(state_dict.get("num_updates", self.num_updates))


def make_target_updater(cfg: TargetUpdateConfig, loss_module: LossModule
                        ) -> PeriodicSoftUpdate | SoftUpdate:
    """``kind="periodic"``: eq. 19 with (FA, FQ); ``kind="soft"``: TorchRL's ``SoftUpdate``."""
    if cfg.kind == "soft":
        return SoftUpdate(loss_module, tau=cfg.tau)
    return PeriodicSoftUpdate(loss_module, tau=cfg.tau, actor_period=cfg.fa,
                              critic_period=cfg.fq)


__all__ = ["TARGET_UPDATE_KINDS", "PeriodicSoftUpdate", "TargetUpdateConfig",
           "make_target_updater"]
