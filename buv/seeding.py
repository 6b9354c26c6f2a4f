"""One run seed, many independent random streams.

Every random number a run draws comes from a stream derived from the run's ``seed`` through
``numpy.random.SeedSequence``: stream ``name`` is ``SeedSequence(seed, spawn_key=(key(name),))``,
where ``key`` is a stable 32-bit hash of the name. So

- two streams of one run never share a seed (unlike hand-assigned offsets ``seed + 1``, which
  collide across runs: seed 7's second stream is seed 8's first);
- a stream's seed depends only on ``(seed, name)``, not on which other streams a run asks for or in
  which order, so adding a stream (a new disturbance, say) changes no other stream.

Usage::

    seeds = RunSeeds(cfg.seed)
    env = make_env(16, seed=seeds.seed("env"))
    gen = seeds.torch_generator("replay")          # a torch.Generator seeded for that stream
    rng = seeds.numpy_generator("report.bootstrap")
"""

from __future__ import annotations

import zlib

import numpy as np
import torch

__all__ = ["RunSeeds", "stream_seed"]


def _key(name: str) -> int:
    if not isinstance(name, str) or not name:
        raise ValueError(f"stream name={name!r} is not allowed: it must be a non-empty string")
    return zlib.crc32(name.encode())


def stream_seed(seed: int, name: str) -> int:
    """The 63-bit seed of stream ``name`` of run ``seed`` (fits ``torch.Generator.manual_seed``)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed: seed must be an integer >= 0")
    ss = np.random.SeedSequence(int(seed), spawn_key=(_key(name),))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


class RunSeeds:
    """The named random streams of one run (see the module docstring)."""

    def __init__(self, seed: int):
        stream_seed(seed, "check")  # validates seed
        self.root = int(seed)

    def seed(self, name: str) -> int:
        """An integer seed for stream ``name`` (for APIs that take an int seed)."""
        return stream_seed(self.root, name)

    def torch_generator(self, name: str, device: torch.device | str = "cpu") -> torch.Generator:
        gen = torch.Generator(device=device)
        gen.manual_seed(self.seed(name))
        return gen

    def numpy_generator(self, name: str) -> np.random.Generator:
        return np.random.default_rng(self.seed(name))

    def __repr__(self) -> str:
        return f"RunSeeds({self.root})"
