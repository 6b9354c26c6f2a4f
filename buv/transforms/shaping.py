"""``GompertzShaping``: the deployment shaping of eq. 21 as an action transform."""

from __future__ import annotations

import torch
from torchrl.envs import Transform

from buv.transforms.config import ShapingConfig


def round_half_away(x: torch.Tensor) -> torch.Tensor:
    """round() as the paper's engineers meant it: halves go away from zero (torch.round goes to even)."""
    return torch.sign(x) * torch.floor(x.abs() + 0.5)


def gompertz(f: torch.Tensor, k: float = 0.0577, a: float = 1.5974, b: float = 5.0,
             quantum: float = 0.1) -> torch.Tensor:
    """Eq. 21 on fin frequencies ``f`` in [-1, 1]; 0.1 maps to 0.1 and 1 to 0.6."""
    af = f.abs()
    steps = 1.0 / quantum
    # 1e-6 guards 10 k a^(b^0.1) = 1.0002 and friends against float32 error at the rounding edge.
    curve = torch.sign(f) * round_half_away(steps * k * torch.pow(a, torch.pow(b, af)) + 1e-6) / steps
    small = round_half_away(steps * f) / steps
    return torch.where(af >= 0.1, curve, small)


class GompertzShaping(Transform):
    """Reshapes the policy's ``action`` before the env executes it (eq. 21). The rollout keeps the
    raw policy action under ``action``; the env reports the executed one as ``fin_command``."""

    def __init__(self, cfg: ShapingConfig | None = None, action_key: str = "action"):
        cfg = ShapingConfig() if cfg is None else cfg
        super().__init__(in_keys_inv=[action_key], out_keys_inv=[action_key])
        self.cfg = cfg

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        c = self.cfg
        return gompertz(action.clamp(-1.0, 1.0), c.k, c.a, c.b, c.quantum)
