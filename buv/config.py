"""The typed training configuration: one dataclass per Hydra group, registered in Hydra's
ConfigStore (BenchMARL's pattern), so that ``python -m buv.train`` rejects a wrong type or an
unknown key while composing, naming the key, and ``load_config`` rejects a wrong value (a negative
learning rate, an unknown algorithm) before anything is built.

The sections of each concern live with the code that uses them and are reused here, not copied:
``env`` is ``buv.envs.EnvConfig`` (its ``sim``, ``task`` and ``disturbance`` are the Hydra groups
``sim``, ``task``, ``disturbance``), ``algo`` / ``target_update`` come from ``buv.algorithms``,
``model`` from ``buv.models``, ``exploration`` / ``supervision`` from ``buv.policy``, ``replay``
from ``buv.replay`` and ``pid`` from ``buv.control``. The loop's own sections are below.

Usable without Hydra: ``load_config({"algo": {"name": "td3"}, "total_frames": 1000})``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from buv.algorithms import AlgoConfig, TargetUpdateConfig
from buv.control import PIDConfig
from buv.envs import EnvConfig
from buv.models import ModelConfig
from buv.policy import ExplorationConfig, SupervisionConfig
from buv.replay import ReplayConfig
from buv.training.collect import INIT_POLICIES
from buv.training.logging import LOGGER_BACKENDS, WANDB_MODES

DEVICES = re.compile(r"^(cpu|cuda(:\d+)?|mps)$")


class ConfigError(ValueError):
    """A configuration value that is not allowed; the message names the key."""


def _bad(key: str, value, allowed: str) -> ConfigError:
    return ConfigError(f"{key}={value!r} is not allowed: {key} must be {allowed}")


def _int_ge(key: str, v, lo: int) -> None:
    if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
        raise _bad(key, v, f"an integer >= {lo}")


# --- the loop's own sections ----------------------------------------------------------------------
@dataclass
class CollectorConfig:
    """Experience collection (Algorithm 1, lines 6-15), over ``num_envs`` vehicles at once."""

    frames_per_batch: int = 256  # [frames] vehicle control steps per collector batch (num_envs x steps)
    init_frames: int = 4096  # [frames] collected by init_policy before the first gradient update
    init_policy: str = "auto"  # warm-up actions: random | pid | auto (pid with supervision, else random)
    utd_ratio: float = 0.25  # update-to-data ratio: gradient updates per collected frame

    def validate(self) -> None:
        _int_ge("collector.frames_per_batch", self.frames_per_batch, 1)
        _int_ge("collector.init_frames", self.init_frames, 0)
        if self.init_policy not in (*INIT_POLICIES, "auto"):
            raise _bad("collector.init_policy", self.init_policy, f"one of {(*INIT_POLICIES, 'auto')}")
        if not (math.isfinite(self.utd_ratio) and self.utd_ratio > 0):
            raise _bad("collector.utd_ratio", self.utd_ratio, "a finite number > 0")


@dataclass
class EvalConfig:
    """Evaluation during training: the deterministic policy from the paper's four starts."""

    enabled: bool = True  # evaluate (and keep best.pt) during training
    interval_frames: int = 5_000  # K [frames]: evaluate every K collected frames (and at the end)
    hold_min: float = 0.95  # fraction of the steps after the first reach in tolerance that counts as holding
    pid_baseline: bool = True  # also evaluate the PID supervisor once, for comparison (logged as pid/*)

    def validate(self) -> None:
        _int_ge("eval.interval_frames", self.interval_frames, 1)
        if not 0 <= self.hold_min <= 1:
            raise _bad("eval.hold_min", self.hold_min, "in [0, 1]")


@dataclass
class LoggerConfig:
    """Where metrics go (``metrics.csv`` in the run dir is written whatever the backend)."""

    backend: str = "wandb"  # wandb | csv | tensorboard | none (TorchRL's loggers)
    mode: str = "offline"  # wandb: offline (no account, no network) | online | disabled
    project: str = "buv"  # wandb project
    entity: str | None = None  # wandb entity (team or user); None = the account's default
    name: str | None = None  # run-name prefix; None = <algo>-<supervision>-<task>-s<seed>
    interval_frames: int = 2048  # [frames] log training metrics about every this many frames
    progress_bar: bool = True  # tqdm bar with live reward and success

    def validate(self) -> None:
        if self.backend not in LOGGER_BACKENDS:
            raise _bad("logger.backend", self.backend, f"one of {LOGGER_BACKENDS}")
        if self.mode not in WANDB_MODES:
            raise _bad("logger.mode", self.mode, f"one of {WANDB_MODES}")
        _int_ge("logger.interval_frames", self.interval_frames, 1)


@dataclass
class CheckpointConfig:
    """``checkpoints/last.pt`` and ``best.pt`` in the run dir, written atomically."""

    enabled: bool = True  # write checkpoints
    interval_frames: int = 20_000  # [frames] write last.pt about every this many frames (and at the end)

    def validate(self) -> None:
        _int_ge("checkpoint.interval_frames", self.interval_frames, 1)


@dataclass
class TrainConfig:
    """``python -m buv.train``: everything a training run needs (Hydra's primary config)."""

    num_threads: int = 1  # torch intra-op threads, applied first (>1 on a busy 2-core box: MKL ~1000x slower)
    seed: int = 0  # seeds torch, the envs, the policy's schedules
    total_frames: int = 180_000  # [frames] vehicle control steps to collect in all (Algorithm 1's M x T x N)
    num_envs: int = 16  # N: vehicles simulated in parallel (one batched env)
    device: str = "cpu"  # torch device of envs, nets and buffer
    resume: str | None = None  # a run dir (or .pt) to continue from; output goes to that run dir
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    target_update: TargetUpdateConfig = field(default_factory=TargetUpdateConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    supervision: SupervisionConfig = field(default_factory=SupervisionConfig)
    pid: PIDConfig = field(default_factory=PIDConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    env: EnvConfig = field(default_factory=EnvConfig)

    @property
    def init_policy(self) -> str:
        p = self.collector.init_policy
        return ("pid" if self.supervision.enabled else "random") if p == "auto" else p

    @property
    def needs_pid(self) -> bool:
        return self.supervision.enabled or self.init_policy == "pid"

    @property
    def updates_per_batch(self) -> int:
        return max(1, round(self.collector.utd_ratio * self.collector.frames_per_batch))

    def validate(self) -> None:
        _int_ge("num_threads", self.num_threads, 1)
        _int_ge("total_frames", self.total_frames, 1)
        _int_ge("num_envs", self.num_envs, 1)
        if not DEVICES.match(self.device):
            raise _bad("device", self.device, "cpu, cuda, cuda:<i> or mps")
        if self.collector.frames_per_batch % self.num_envs:
            raise _bad("collector.frames_per_batch", self.collector.frames_per_batch,
                       f"a multiple of num_envs={self.num_envs}")
        sections = {"algo": self.algo, "model": self.model, "target_update": self.target_update,
                    "exploration": self.exploration, "supervision": self.supervision,
                    "pid": self.pid, "replay": self.replay, "collector": self.collector,
                    "eval": self.eval, "logger": self.logger, "checkpoint": self.checkpoint,
                    "env": self.env}
        for key, section in sections.items():
            _validate_section(key, section)


_OWN_PREFIX = {"target_update": "target", "env": ""}  # prefixes the sections' own messages use


def _validate_section(key: str, section) -> None:
    """Run a section's ``validate()`` and make its message name the key as it is spelled in this
    config (``target_update.tau``, ``env.task.max_steps``)."""
    try:
        section.validate()
    except ConfigError:
        raise
    except ValueError as err:
        msg = str(err)
        own = _OWN_PREFIX.get(key, key)
        if own and msg.startswith(own + ".") and own != key:
            msg = key + msg[len(own):]
        elif not own:
            msg = f"{key}.{msg}"
        elif not msg.startswith(key + "."):
            msg = f"{key}: {msg}"
        raise ConfigError(msg) from err


# --- loading ------------------------------------------------------------------------------------
def load_config(cfg: DictConfig | Mapping[str, Any] | TrainConfig | None = None) -> TrainConfig:
    """Merge ``cfg`` (Hydra's composed config, a plain mapping, or a ``TrainConfig``) onto the
    schema, convert to dataclasses and validate. Wrong keys, types and values raise
    ``ConfigError`` naming the key. Hydra's own ``hydra`` node, if present, is ignored."""
    schema = OmegaConf.structured(TrainConfig)
    try:
        if isinstance(cfg, TrainConfig):
            merged = OmegaConf.merge(schema, OmegaConf.structured(cfg))
        elif cfg is not None:
            node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))
            node = OmegaConf.masked_copy(node, [k for k in node.keys() if k != "hydra"]) \
                if "hydra" in node else node
            merged = OmegaConf.merge(schema, node)
        else:
            merged = schema
        out: TrainConfig = OmegaConf.to_object(merged)
    except OmegaConfBaseException as err:
        key = getattr(err, "full_key", None)
        head = str(err).splitlines()[0]
        raise ConfigError(f"{key}: {head}" if key else head) from err
    out.validate()
    return out


def to_container(cfg: TrainConfig) -> dict:
    """The config as plain dicts (for logging, hashing, saving)."""
    return OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True)


def register_configs() -> None:
    """Store the schema behind ``conf/config.yaml`` (whose defaults list starts with
    ``train_schema``): every group file then merges into a typed node, so that a typo'd key or a
    wrong type fails while Hydra composes, naming the key."""
    ConfigStore.instance().store(name="train_schema", node=TrainConfig)


register_configs()

__all__ = ["CheckpointConfig", "CollectorConfig", "ConfigError", "EvalConfig", "LoggerConfig",
           "TrainConfig", "load_config", "register_configs", "to_container"]
