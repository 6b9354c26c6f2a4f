"""Batched target motion in the world frame: static, straight line, random walk (section VII)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from buv.sim.params import _require

TARGET_KINDS = ("static", "line", "random_walk")


@dataclass
class TargetConfig:
    """How the target moves; it always starts at the world origin (the paper's setting)."""

    kind: str = "static"  # one of static, line, random_walk
    speed: float = 0.03  # [m/s] line: constant speed; random_walk: initial mean speed
    direction_min_deg: float = -180.0  # [deg] line: heading of travel drawn uniformly in [min, max]
    direction_max_deg: float = 180.0  # [deg]
    walk_std: float = 0.02  # [m/s / sqrt(s)] random_walk: velocity diffusion (Ornstein-Uhlenbeck)
    walk_tau: float = 5.0  # [s] random_walk: velocity mean-reversion time
    max_speed: float = 0.08  # [m/s] random_walk: speed cap (the vehicle tops out near 0.15 m/s)

    def validate(self) -> None:
        _require(self.kind in TARGET_KINDS, "task.target.kind", self.kind, f"one of {TARGET_KINDS}")
        _require(self.speed >= 0, "task.target.speed", self.speed, ">= 0 [m/s]")
        _require(self.direction_min_deg <= self.direction_max_deg, "task.target.direction_min_deg",
                 self.direction_min_deg, f"<= direction_max_deg={self.direction_max_deg}")
        _require(self.walk_std >= 0, "task.target.walk_std", self.walk_std, ">= 0")
        _require(self.walk_tau > 0, "task.target.walk_tau", self.walk_tau, "> 0 [s]")
        _require(self.max_speed > 0, "task.target.max_speed", self.max_speed, "> 0 [m/s]")
        if self.kind == "random_walk":
            _require(self.speed <= self.max_speed, "task.target.speed", self.speed,
                     f"<= max_speed={self.max_speed} for a random walk")


class TargetMotion:
    """Positions ``pos`` [N, 2] and velocities ``vel`` [N, 2] of N targets (world frame, m)."""

    def __init__(self, cfg: TargetConfig, num_envs: int, device=None, dtype=torch.float32):
        cfg.validate()
        self.cfg = cfg
        self.pos = torch.zeros(num_envs, 2, device=device, dtype=dtype)
        self.vel = torch.zeros(num_envs, 2, device=device, dtype=dtype)

    def reset(self, mask: torch.Tensor, generator: torch.Generator | None) -> None:
        """Put the masked targets back at the origin with a fresh velocity."""
        n = self.pos.shape[0]
        self.pos = torch.where(mask[:, None], torch.zeros_like(self.pos), self.pos)
        if self.cfg.kind == "static":
            return
        lo, hi = math.radians(self.cfg.direction_min_deg), math.radians(self.cfg.direction_max_deg)
        heading = lo + (hi - lo) * torch.rand(n, generator=generator, device=self.pos.device,
                                              dtype=self.pos.dtype)
        vel = self.cfg.speed * torch.stack((torch.cos(heading), torch.sin(heading)), -1)
        self.vel = torch.where(mask[:, None], vel, self.vel)

    def step(self, dt: float, generator: torch.Generator | None) -> None:
        cfg = self.cfg
        if cfg.kind == "random_walk":
            noise = torch.randn(self.vel.shape, generator=generator, device=self.vel.device,
                                dtype=self.vel.dtype)
            vel = self.vel * (1.0 - dt / cfg.walk_tau) + cfg.walk_std * math.sqrt(dt) * noise
            speed = vel.norm(dim=-1, keepdim=True).clamp_min(1e-9)
            self.vel = vel * (cfg.max_speed / speed).clamp(max=1.0)
        if cfg.kind != "static":
            self.pos = self.pos + self.vel * dt
