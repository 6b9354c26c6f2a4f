"""``TrackingState``: the MDP observation of eq. 5/6, scaled for the networks."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from buv.validation import check, join


@dataclass
class ObservationConfig:
    """Scales that bring each state component of eq. 5 to order one (no raw mm into an MLP)."""

    scale: list[float] = field(default_factory=lambda: [0.4, 0.3, 0.8, 0.15, 0.4])  # dx [m], dy [m], dpsi [rad], u [m/s], r [rad/s]

    def validate(self, prefix: str = "observation") -> None:
        check(join(prefix, "scale"), self.scale,
              len(self.scale) == 5 and all(0 < s < float("inf") for s in self.scale),
              "five finite numbers > 0 for dx, dy, dpsi, u, r")


def tracking_state(target_body: torch.Tensor, velocity: torch.Tensor, p_c: torch.Tensor,
                   inv_scale: torch.Tensor, tolerance: float) -> torch.Tensor:
    """Eq. 5 on plain tensors: ``target_body`` [..., 3] (x_o, y_o [m], bearing [rad]) and
    ``velocity`` [..., 3] (u, v [m/s], r [rad/s]) -> [..., 6]. ``TrackingState`` and the exported
    policy of ``buv.export`` both compute the observation with it."""
    dp = target_body[..., :2] - p_c
    d_flag = (dp.norm(dim=-1, keepdim=True) < tolerance).to(target_body.dtype)
    raw = torch.cat((dp, target_body[..., 2:3], velocity[..., 0:1], velocity[..., 2:3]), -1)
    return torch.cat((d_flag, raw * inv_scale), -1)


class TrackingState(Transform):
    """Writes ``observation`` = [D, dx/s1, dy/s2, dpsi/s3, u/s4, r/s5] (eq. 5) from the raw keys.

    dx, dy are the target's body-frame position minus P_c; dpsi is its bearing minus psi_c = 0;
    D is 1 while ||(dx, dy)|| < tolerance (eq. 2). D is computed from the ``target_body`` this
    transform sees, so a state disturbance placed before it corrupts D consistently.
    """

    def __init__(self, workspace_center: tuple[float, float], tolerance: float,
                 cfg: ObservationConfig | None = None, out_key: str = "observation"):
        cfg = ObservationConfig() if cfg is None else cfg
        super().__init__(in_keys=["target_body", "vehicle_velocity"], out_keys=[out_key])
        self.register_buffer("p_c", torch.tensor(workspace_center, dtype=torch.float32))
        self.register_buffer("inv_scale", 1.0 / torch.tensor(cfg.scale, dtype=torch.float32))
        self.tolerance = float(tolerance)
        self.out_key = out_key

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        td.set(self.out_key, tracking_state(td.get("target_body"), td.get("vehicle_velocity"),
                                            self.p_c, self.inv_scale, self.tolerance))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_key] = Unbounded(
            shape=(*observation_spec.shape, 6), dtype=torch.float32, device=observation_spec.device)
        return observation_spec
