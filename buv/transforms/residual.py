"""``ResidualPID``: the agent's action as a correction to the PID of eq. 17 (ours, not the paper's).

    executed = clip(pid(target_body) + scale * action, -1, 1)
(``before_clip``: ``clip(pid_sum(target_body) + scale * action, -1, 1)``, the PID's weighted sums
of eq. 17 before its own clip.)

The paper's supervisor hands the PID's action to the agent with a decaying probability; here the
PID acts on every step and the agent learns what to add, so a policy that outputs zeros is the
PID, and what the agent learns is what the PID lacks (a moving target's feed-forward, a push's
rejection). The PID runs on the observed ``target_body`` (after a state disturbance, as the PID
baseline sees it), its integrals and previous errors held per vehicle in the transform and zeroed
at each (partial) reset, the PID baseline's state semantics. The rollout keeps the agent's action
under ``action``; the env reports the executed command as ``fin_command``. ``penalty`` > 0
(training only) subtracts ``penalty * ||scale * action||^2`` from the step's reward.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform

from buv.control.pid import PIDSupervisor
from buv.transforms._common import reset_mask
from buv.transforms.config import ResidualConfig


def residual_command(pid: PIDSupervisor, target_body: torch.Tensor, state: torch.Tensor,
                     correction: torch.Tensor, before_clip: bool
                     ) -> tuple[torch.Tensor, torch.Tensor]:
    """The executed fin command [..., 2] of the residual action space, clip(pid + correction, -1,
    1) with ``correction`` = scale * action (the PID's sums before their clip with
    ``before_clip``), and the PID's next state. One definition for the env (``ResidualPID``) and
    the exported graph (``buv.export``)."""
    pid_action, state = pid.control(target_body, state, clip=not before_clip)
    return (pid_action + correction).clamp(-1.0, 1.0), state


class ResidualPID(Transform):
    """Adds the PID's fin command to the agent's ``action`` before the env executes it (an inverse,
    i.e. action, transform: after the other action transforms in a Compose, whose inverses run
    from the end, so that it acts first and the shaping and the control disturbance act on the
    sum)."""

    def __init__(self, cfg: ResidualConfig, control_dt: float, workspace_center: Sequence[float],
                 action_key: str = "action"):
        super().__init__(in_keys_inv=[action_key], out_keys_inv=[action_key])
        self.pid = PIDSupervisor(cfg.pid, control_dt, workspace_center)
        self.scale = float(cfg.scale)
        self.before_clip = bool(cfg.before_clip)
        self.penalty = float(cfg.penalty)
        self.state: torch.Tensor | None = None  # [N, state_dim]: the PID's memory per vehicle
        # [N]: the squared correction of the step in flight; the step's input holds the executed
        # command under the action key by the time the reward is known, not the correction.
        self._correction_sq: torch.Tensor | None = None

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        tb = tensordict.get("target_body")
        if self.state is None or self.state.shape[:-1] != tb.shape[:-1]:
            self.state = torch.zeros(*tb.shape[:-1], self.pid.state_dim, dtype=tb.dtype,
                                     device=tb.device)
        key = self.in_keys_inv[0]
        correction = self.scale * tensordict.get(key)
        if self.penalty:
            self._correction_sq = correction.square().sum(-1, keepdim=True)
        command, self.state = residual_command(self.pid, tb, self.state, correction,
                                               self.before_clip)
        tensordict.set(key, command)
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self.penalty:
            reward = next_tensordict.get("reward")
            next_tensordict.set("reward", reward - self.penalty * self._correction_sq.reshape(reward.shape))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        if self.state is not None:
            mask = reset_mask(tensordict, tensordict_reset.batch_size, self.state.device)
            self.state = self.state.masked_fill(mask.reshape(*mask.shape, 1), 0.0)
        return tensordict_reset


__all__ = ["ResidualPID", "residual_command"]
