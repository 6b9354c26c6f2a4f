"""``TrackingReward``: the single-step reward of eq. 7 plus a terminal penalty for a lost target."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from buv.transforms.config import RewardConfig

COMPONENTS = ("reward_bonus", "reward_heading", "reward_position", "reward_energy", "reward_lost")


class TrackingReward(Transform):
    """Computes ``reward`` (eq. 7) from the true state in the next tensordict, and writes each term
    as an observation key (``reward_bonus`` ... ``reward_lost``) for logging. It reads the env's
    raw keys, so place it before any state disturbance: the reward judges the real state."""

    def __init__(self, workspace_center: tuple[float, float], cfg: RewardConfig | None = None):
        cfg = RewardConfig() if cfg is None else cfg
        super().__init__(in_keys=["target_body", "vehicle_velocity", "in_tolerance", "terminated"],
                         out_keys=["reward"])
        self.cfg = cfg
        self.register_buffer("p_c", torch.tensor(workspace_center, dtype=torch.float32))
        self.register_buffer("rho3", torch.tensor(cfg.rho3, dtype=torch.float32))

    def terms(self, td: TensorDictBase) -> dict[str, torch.Tensor]:
        tb, vel = td.get("target_body"), td.get("vehicle_velocity")
        c = self.cfg
        v = torch.stack((vel[..., 0], vel[..., 2]), -1)
        return {
            "reward_bonus": c.r0 * td.get("in_tolerance").to(tb.dtype),
            "reward_heading": -c.rho1 * tb[..., 2:3].abs(),
            "reward_position": -(c.rho2 + c.train_rho2) * (tb[..., :2] - self.p_c).norm(dim=-1, keepdim=True),
            "reward_energy": -(v * v * self.rho3).sum(-1, keepdim=True),
            "reward_lost": c.lost_penalty * td.get("terminated").to(tb.dtype),
        }

    # ``mdp_step`` / ``mdp_reset`` are the transform on plain mappings of tensors (a tensordict or
    # a dict): ``_step`` / ``_reset`` apply them, and ``buv.make_env``'s fused step calls them on
    # dicts, so both paths run the same arithmetic.
    mdp_prev_keys: tuple[str, ...] = ()

    def mdp_step(self, prev, nxt) -> dict[str, torch.Tensor]:
        """The entries this transform adds to the step's output ``nxt`` (``prev``: the step's input)."""
        out = self.terms(nxt)
        out["reward"] = sum(out.values())
        return out

    def mdp_reset(self, nxt) -> dict[str, torch.Tensor]:
        """The entries this transform adds to a reset's output ``nxt``, for every row."""
        ref = nxt.get("in_tolerance")
        return {k: torch.zeros(ref.shape, dtype=torch.float32, device=ref.device) for k in COMPONENTS}

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict.update(self.mdp_step(tensordict, next_tensordict))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return tensordict_reset.update(self.mdp_reset(tensordict_reset))

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        for k in COMPONENTS:
            observation_spec[k] = Unbounded(shape=(*observation_spec.shape, 1), dtype=torch.float32,
                                            device=observation_spec.device)
        return observation_spec

    def transform_reward_spec(self, reward_spec: Composite) -> Composite:
        reward_spec["reward"] = Unbounded(shape=(*reward_spec.shape, 1), dtype=torch.float32,
                                          device=reward_spec.device)
        return reward_spec
