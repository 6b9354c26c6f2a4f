"""Collection: a ``torchrl.collectors.Collector`` over the batched env of ``buv.make_env``.

The first ``init_frames`` frames come from a warm-up policy (uniform random actions, or the PID
supervisor's) instead of the learner's; the loop switches it off by frame count, so a resumed run
past the warm-up goes straight to the learner's policy.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector
from torchrl.envs import EnvBase

from buv.control import PIDSupervisor
from buv.envs import EnvConfig, make_env


def make_train_env(num_envs: int, env_cfg: EnvConfig, pid: PIDSupervisor | None, device="cpu",
                   seed: int | None = None) -> EnvBase:
    """``buv.make_env(num_envs)`` with the PID's state primer appended when a PID runs."""
    transforms = [pid.make_primer()] if pid is not None else []
    return make_env(num_envs, cfg=env_cfg, device=device, seed=seed, transforms=transforms)


class WarmupPolicy(TensorDictModuleBase):
    """Runs ``policy`` (so every key it writes exists in every batch), then, while ``active``,
    replaces the executed ``action`` by a uniform random one or by ``pid_action`` (which
    ``policy`` must write in ``pid`` mode) and marks it in ``supervised``. Random actions come
    from ``generator`` (its own seeded stream; None: torch's global generator)."""

    def __init__(self, policy, mode: str, generator: torch.Generator | None = None):
        super().__init__()
        self.policy, self.mode, self.generator = policy, mode, generator
        self.in_keys = list(getattr(policy, "in_keys", []))
        self.out_keys = list(dict.fromkeys([*getattr(policy, "out_keys", []), "action", "supervised"]))
        self.active = True

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td = self.policy(td)
        action = td.get("action")
        if self.active:
            if self.mode == "random":
                g = self.generator
                action = torch.rand(action.shape, generator=g, dtype=action.dtype,
                                    device=action.device if g is None else g.device
                                    ).to(action.device) * 2 - 1
                supervised = torch.zeros(*action.shape[:-1], 1, dtype=torch.bool, device=action.device)
            else:
                action = td.get("pid_action").clone()
                supervised = torch.ones(*action.shape[:-1], 1, dtype=torch.bool, device=action.device)
            td.set("action", action)
            td.set("supervised", supervised)
        elif "supervised" not in td.keys():
            td.set("supervised", torch.zeros(*action.shape[:-1], 1, dtype=torch.bool,
                                             device=action.device))
        return td


def make_collector(env: EnvBase, policy, frames_per_batch: int, total_frames: int,
                   device="cpu") -> Collector:
    """A single-process collector: the env is already batched over vehicles, so one batch is
    ``frames_per_batch // num_envs`` vector steps of all vehicles. ``total_frames=-1`` runs until
    the loop stops it (the loop owns the frame budget, which survives a resume)."""
    return Collector(env, policy, frames_per_batch=frames_per_batch, total_frames=total_frames,
                     device=device, auto_register_policy_transforms=False, trust_policy=True)
