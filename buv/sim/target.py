"""Batched target motion in the world frame: static, straight line, random walk (section VII), or a
per-episode mixture of the three (a training distribution for one policy that tracks all of them)."""

from __future__ import annotations

import math

import torch

from buv.sim.params import MOTIONS, TARGET_KINDS, TargetConfig


class TargetMotion:
    """Positions ``pos`` [N, 2] and velocities ``vel`` [N, 2] of N targets (world frame, m), and
    each target's motion ``motion`` [N] (an index into ``MOTIONS``, redrawn per episode in a
    mixture)."""

    def __init__(self, cfg: TargetConfig, num_envs: int, device=None, dtype=torch.float32):
        self.cfg = cfg
        self.pos = torch.zeros(num_envs, 2, device=device, dtype=dtype)
        self.vel = torch.zeros(num_envs, 2, device=device, dtype=dtype)
        code = MOTIONS.index(cfg.kind) if cfg.kind in MOTIONS else 0
        self.motion = torch.full((num_envs,), code, device=device, dtype=torch.int64)
        w = torch.tensor(cfg.mixture, dtype=torch.float64)
        self._cdf = (w.cumsum(0) / w.sum()).to(device=device, dtype=dtype)

    def reset(self, mask: torch.Tensor, generator: torch.Generator | None) -> None:
        """Put the masked targets back at the origin with a fresh velocity (and, in a mixture, a
        fresh motion). The draws of a single-motion target are those of earlier versions, so a
        seed replays the same episodes."""
        cfg = self.cfg
        n, dev, dt = self.pos.shape[0], self.pos.device, self.pos.dtype
        self.pos = torch.where(mask[:, None], torch.zeros_like(self.pos), self.pos)
        if cfg.kind == "static":
            return
        lo, hi = math.radians(cfg.direction_min_deg), math.radians(cfg.direction_max_deg)
        heading = lo + (hi - lo) * torch.rand(n, generator=generator, device=dev, dtype=dt)
        speed = torch.full((n,), cfg.speed, device=dev, dtype=dt)
        if cfg.speed_min is not None:
            u = torch.rand(n, generator=generator, device=dev, dtype=dt)
            speed = cfg.speed_min + (cfg.speed - cfg.speed_min) * u
        vel = speed[:, None] * torch.stack((torch.cos(heading), torch.sin(heading)), -1)
        if cfg.kind == "mixture":
            u = torch.rand(n, 1, generator=generator, device=dev, dtype=dt)
            motion = (u > self._cdf[:-1]).sum(-1)  # inverse CDF over static, line, random_walk
            self.motion = torch.where(mask, motion, self.motion)
            vel = vel.masked_fill((motion == 0)[:, None], 0.0)
        self.vel = torch.where(mask[:, None], vel, self.vel)

    def step(self, dt: float, generator: torch.Generator | None) -> None:
        cfg = self.cfg
        if cfg.kind == "static":
            return
        if cfg.kind in ("random_walk", "mixture"):
            noise = torch.randn(self.vel.shape, generator=generator, device=self.vel.device,
                                dtype=self.vel.dtype)
            vel = self.vel * (1.0 - dt / cfg.walk_tau) + cfg.walk_std * math.sqrt(dt) * noise
            speed = vel.norm(dim=-1, keepdim=True).clamp_min(1e-9)
            vel = vel * (cfg.max_speed / speed).clamp(max=1.0)
            self.vel = vel if cfg.kind == "random_walk" else torch.where(
                (self.motion == 2)[:, None], vel, self.vel)
        self.pos = self.pos + self.vel * dt


__all__ = ["MOTIONS", "TARGET_KINDS", "TargetConfig", "TargetMotion"]
