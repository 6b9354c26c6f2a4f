"""Batched target motion in the world frame: static, straight line, random walk (section VII)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from buv.validation import choice, join, number, positive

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

    def validate(self, prefix: str = "task.target") -> None:
        choice(join(prefix, "kind"), self.kind, TARGET_KINDS)
        positive(join(prefix, "max_speed"), self.max_speed, unit="[m/s]")
        hi = self.max_speed if self.kind == "random_walk" else None
        number(join(prefix, "speed"), self.speed, lo=0, hi=hi,
               unit="[m/s]" + (" (max_speed bounds a random walk)" if hi is not None else ""))
        number(join(prefix, "direction_max_deg"), self.direction_max_deg, unit="[deg]")
        number(join(prefix, "direction_min_deg"), self.direction_min_deg,
               hi=self.direction_max_deg, unit="[deg] (direction_max_deg bounds it)")
        number(join(prefix, "walk_std"), self.walk_std, lo=0)
        positive(join(prefix, "walk_tau"), self.walk_tau, unit="[s]")


class TargetMotion:
    """Positions ``pos`` [N, 2] and velocities ``vel`` [N, 2] of N targets (world frame, m)."""

    def __init__(self, cfg: TargetConfig, num_envs: int, device=None, dtype=torch.float32):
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
