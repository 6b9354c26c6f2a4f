"""The behaviour policy of Algorithm 1: actor -> exploration noise (eq. 20) -> PID -> mixer (eq. 18).

``make_exploration_policy`` composes the modules; the returned ``Schedules`` owns everything that
anneals (the counters t of eqs. 18 and 20) and their random generators, so that the training loop
advances them explicitly and a checkpoint restores them (``state_dict`` / ``load_state_dict``).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import torch
from tensordict.nn import TensorDictModuleBase, TensorDictSequential

from buv.policy.exploration import DecayingGaussianNoise, ExplorationConfig, ScheduleCounter
from buv.policy.supervision import SupervisionConfig, SupervisionMixer
from buv.seeding import RunSeeds


class Schedules:
    """The annealed parts of the behaviour policy: the noise std c_t (eq. 20) and the supervision
    probability PRO_t (eq. 18). Nothing else in the policy changes over training."""

    def __init__(self, noise: DecayingGaussianNoise | None, mixer: SupervisionMixer):
        self.noise, self.mixer = noise, mixer

    @property
    def modules(self) -> dict[str, ScheduleCounter]:
        return {k: m for k, m in (("noise", self.noise), ("mixer", self.mixer)) if m is not None}

    def advance(self, frames: int | torch.Tensor = 0, episodes: int | torch.Tensor = 0,
                steps: int | torch.Tensor = 0) -> None:
        """Count the frames (vehicle steps), finished episodes and control steps of the loop
        (``num_envs`` frames each) of the last collection; each schedule moves by the one its
        ``unit`` names."""
        for m in self.modules.values():
            m.advance(frames, episodes, steps)

    def metrics(self) -> dict[str, torch.Tensor]:
        """``pro_t`` (0 when supervision is off) and ``noise_std`` (0 when noise is off), as 0-d
        tensors (no host sync)."""
        pro_t = self.mixer.pro_t()
        std = self.noise.std() if self.noise is not None else torch.zeros_like(pro_t)
        return {"pro_t": pro_t, "noise_std": std}

    def state_dict(self) -> dict[str, Any]:
        """Counters and generator states of each schedule, as a snapshot (deep copy: a module's
        ``state_dict`` references its live buffers, which ``advance`` mutates)."""
        return copy.deepcopy({k: m.state_dict() for k, m in self.modules.items()})

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        mods = self.modules
        if set(state) != set(mods):
            raise ValueError(f"schedule state has {sorted(state)}, this policy {sorted(mods)}")
        for k, m in mods.items():
            m.load_state_dict(state[k])


def _device_of(module: torch.nn.Module) -> torch.device:
    for p in module.parameters():
        return p.device
    return torch.device("cpu")


def make_exploration_policy(actor: TensorDictModuleBase,
                            exploration_cfg: ExplorationConfig | None = None,
                            supervision_cfg: SupervisionConfig | None = None,
                            pid: TensorDictModuleBase | None = None, *,
                            seed: int | None = None) -> tuple[TensorDictSequential, Schedules]:
    """The behaviour policy ``actor -> noise -> pid -> mixer`` and its ``Schedules``.

    Args:
        actor: ``observation`` -> ``action`` (``buv.models.make_actor``).
        exploration_cfg: eq. 20's noise; ``kind="none"`` leaves the noise module out.
        supervision_cfg: eq. 18; needs ``pid`` when enabled. When disabled the mixer still
            writes ``supervised=False``.
        pid: a module writing ``pid_action`` (``buv.control.PIDSupervisor``); it runs on every
            step, so its recurrent state stays current even when its action is not executed.
        seed: the root of the noise's and the mixer's streams (``buv.seeding``:
            "exploration.noise", "supervision.mixer"); None draws it from torch's global
            generator, so ``torch.manual_seed`` still makes runs repeatable.

    Under ``ExplorationType.DETERMINISTIC`` the policy is the actor's deterministic action
    (no noise, no PID substitution): use that for evaluation.
    """
    exploration_cfg = ExplorationConfig() if exploration_cfg is None else exploration_cfg
    supervision_cfg = SupervisionConfig() if supervision_cfg is None else supervision_cfg
    if supervision_cfg.enabled and pid is None:
        raise ValueError("supervision.enabled=True needs the PID supervisor: pass "
                         "pid=PIDSupervisor(...) (writes 'pid_action'), or set "
                         "supervision.enabled=False")
    if seed is None:
        seed = int(torch.randint(0, 2**62, ()).tolist())
    device = _device_of(actor)
    noise = (None if exploration_cfg.kind == "none" else
             DecayingGaussianNoise.from_config(exploration_cfg,
                                               seed=RunSeeds(seed).seed("exploration.noise"),
                                               device=device))
    mixer = SupervisionMixer.from_config(supervision_cfg,
                                         seed=RunSeeds(seed).seed("supervision.mixer"),
                                         device=device)
    modules = [actor, *(m for m in (noise, pid) if m is not None), mixer]
    return TensorDictSequential(*modules), Schedules(noise, mixer)


__all__ = ["Schedules", "make_exploration_policy"]
