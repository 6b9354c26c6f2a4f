"""What a training config asks of the machine it runs on: a device torch sees, a replay its
torch can build, and memory for the replay buffer. Checked before anything is built
(``buv.train.run``), not in ``TrainConfig.validate``: a checkpoint's config written on a GPU
machine must still load on a laptop (``buv.load_policy``).

(Its own module: ``python -m buv.train``'s functions are pickled by value for joblib / submitit
workers, and torch's ``backends.mps`` module cannot be pickled.)
"""

from __future__ import annotations

import os

import torch

from buv.validation import ConfigError


def check_device(device: str) -> torch.device:
    """``device`` as torch's, where this machine has it; else a ``ConfigError`` saying what it
    has."""
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device={device!r} is not allowed here: torch sees no CUDA GPU "
                          f"(torch {torch.__version__}, CUDA build {torch.version.cuda}); use "
                          "device=cpu, or run where a GPU is visible")
    if dev.type == "cuda" and (dev.index or 0) >= torch.cuda.device_count():
        raise ConfigError(f"device={device!r} is not allowed here: torch sees "
                          f"{torch.cuda.device_count()} GPU(s), cuda:0 to "
                          f"cuda:{torch.cuda.device_count() - 1}")
    if dev.type == "mps" and not torch.backends.mps.is_available():
        raise ConfigError(f"device={device!r} is not allowed here: the MPS backend is not "
                          "available; use device=cpu")
    return dev


def prioritized_replay_loads() -> bool:
    """Whether TorchRL's C++ extension, which holds the prioritized replay's segment trees, loaded
    here: it loads only with the torch it was built against. TorchRL's own import of the trees
    (None where it failed), which its ``PrioritizedSampler`` refuses to start without
    (docs/performance.md, "the device check")."""
    from torchrl.data.replay_buffers.samplers import prioritized

    return prioritized.SumSegmentTreeFp32 is not None and prioritized.MinSegmentTreeFp32 is not None


def check_machine(cfg) -> None:
    """What the config asks of this machine: its device exists, its replay can be built and
    fits."""
    dev = check_device(cfg.device)
    if cfg.replay.kind == "prioritized" and not prioritized_replay_loads():
        import torchrl

        raise ConfigError(
            "replay=prioritized is not allowed here: TorchRL's C++ extension (the prioritized "
            f"replay's segment trees) does not load with torch {torch.__version__} (torchrl "
            f"{torchrl.__version__} was built against another torch; constraints.txt pins the "
            "pair); use replay=uniform, or install the torch of constraints.txt")
    if dev.type == "cuda":
        memory, where = torch.cuda.get_device_properties(dev.index or 0).total_memory, "GPU"
    else:
        memory, where = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"), "machine"
    per = transition_bytes(cfg.env.observation.size)
    need = cfg.replay.size * per
    if need > memory:
        raise ConfigError(
            f"replay.size={cfg.replay.size} is not allowed here: a buffer of that many "
            f"transitions needs at least {need / 2**30:,.0f} GiB (~{per} bytes "
            f"each), more than this {where}'s {memory / 2**30:,.0f} GiB; replay.size must be "
            f"<= {memory // per}")


def transition_bytes(obs_dim: int) -> int:
    """The replay keys' bytes per transition (float32 observation, action, PID action, next
    observation, reward; bool flags; the n-step count): a lower bound, for check_machine."""
    return 4 * (obs_dim + 2 + 2 + obs_dim + 1) + 4 + 8
