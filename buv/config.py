"""The typed training configuration: one dataclass per Hydra group, registered in Hydra's
ConfigStore (BenchMARL's pattern), so that ``python -m buv.train`` rejects a wrong type or an
unknown key while composing, naming the key, and ``load_config`` rejects a wrong value (a negative
learning rate, an unknown algorithm) before anything is built.

The sections of each concern live with the code that uses them and are reused here, not copied:
``env`` is ``buv.envs.EnvConfig`` (its ``sim``, ``task`` and ``disturbance`` are the Hydra groups
``sim``, ``task``, ``disturbance``), ``algo`` / ``target_update`` come from ``buv.algorithms``
(``algo`` is the config dataclass of the registry entry that ``algo.name`` names),
``model`` from ``buv.models``, ``exploration`` / ``supervision`` from ``buv.policy``, ``replay``
from ``buv.replay`` and ``pid`` from ``buv.control``. The loop's own sections are below.

Each is read from its package's torch-free module (``buv.<package>.config``, ``buv.sim.params``,
``buv.envs.task``, the registry), so that this module imports no torch, TensorDict or TorchRL:
Hydra's composition, its errors and its tab completion answer in about a second
(``tests/test_architecture.py`` checks it).

Usable without Hydra: ``load_config({"algo": {"name": <a registry name>}, "total_frames": 1000})``.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, is_dataclass
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from buv.algorithms.config import AlgoConfig, TargetUpdateConfig
from buv.algorithms.registry import ALGORITHMS, DEFAULT, get_algorithm
from buv.control.config import PIDConfig
from buv.envs.config import EnvConfig
from buv.models.config import ModelConfig
from buv.policy.config import ExplorationConfig, SupervisionConfig
from buv.replay.config import ReplayConfig
from buv.validation import ConfigError, check, choice, integer, join, number, positive

DEVICES = re.compile(r"^(cpu|cuda(:\d+)?|mps)$")
INIT_POLICIES = ("random", "pid")  # buv.training.collect.WarmupPolicy's modes
LOGGER_BACKENDS = ("wandb", "csv", "tensorboard", "none")  # buv.training.logging.make_logger's
WANDB_MODES = ("offline", "online", "disabled")
SELECTIONS = ("steps", "reward")  # buv.evaluation.selection_score's orders after the success rate




# --- the loop's own sections ----------------------------------------------------------------------
@dataclass
class CollectorConfig:
    """Experience collection (Algorithm 1, lines 6-15), over ``num_envs`` vehicles at once."""

    frames_per_batch: int = 256  # [frames] vehicle control steps per collector batch (num_envs x steps)
    init_frames: int = 4096  # [frames] collected by init_policy before the first gradient update
    init_policy: str = "auto"  # warm-up actions: random | pid | auto (pid with supervision, else random)
    utd_ratio: float = 0.25  # update-to-data ratio: gradient updates per collected frame

    def validate(self, prefix: str = "collector") -> None:
        integer(join(prefix, "frames_per_batch"), self.frames_per_batch, 1)
        integer(join(prefix, "init_frames"), self.init_frames, 0)
        choice(join(prefix, "init_policy"), self.init_policy, (*INIT_POLICIES, "auto"))
        positive(join(prefix, "utd_ratio"), self.utd_ratio)


@dataclass
class EvalConfig:
    """Evaluation during training (``buv.evaluation``): the deterministic policy on the validation
    set -- ``validation_starts`` random starts inside the camera's view, drawn from the run's
    ``validation`` seed stream, the same every evaluation. ``best.pt`` is chosen on it; results
    are reported on other starts (``python -m buv.eval``: the paper's starts and a test set)."""

    enabled: bool = True  # evaluate (and keep best.pt) during training
    interval_frames: int = 5_000  # K [frames]: evaluate every K collected frames (and at the end)
    validation_starts: int = 16  # episodes of the validation set (one vehicle each, run at once)
    hold_min: float = 0.95  # success needs this hold fraction (steps in tolerance from the first reach on)
    pid_baseline: bool = True  # also evaluate the PID supervisor once on the same set (logged as pid/*)
    # best.pt's order after the validation success rate: "steps" = fewer control steps, then the
    # mean cumulative reward (on a static target, reaching sooner is the reward); "reward" = the
    # mean cumulative reward (on a mixture of targets the steps to first reach say little about
    # tracking a moving one, which the reward does)
    selection: str = "steps"

    def validate(self, prefix: str = "eval") -> None:
        integer(join(prefix, "interval_frames"), self.interval_frames, 1)
        integer(join(prefix, "validation_starts"), self.validation_starts, 1)
        number(join(prefix, "hold_min"), self.hold_min, 0, 1)
        choice(join(prefix, "selection"), self.selection, SELECTIONS)


@dataclass
class LoggerConfig:
    """Where metrics go (``metrics.csv`` in the run dir is written whatever the backend)."""

    backend: str = "wandb"  # wandb | tensorboard (TorchRL's loggers) | csv (metrics.csv only) | none
    mode: str = "offline"  # wandb: offline (no account, no network) | online | disabled
    project: str = "buv"  # wandb project
    entity: str | None = None  # wandb entity (team or user); None = the account's default
    group: str | None = None  # wandb group; None = in a -m sweep its dir (<date>/<time>), else none
    tags: list[str] = field(default_factory=list)  # wandb tags, e.g. logger.tags=[ablation,pid]
    job_type: str = "train"  # wandb job type (the eval and report commands log no runs)
    name: str | None = None  # run-name prefix; None = <algo>-<supervision>-<task>-s<seed>
    interval_frames: int = 2048  # [frames] log training metrics about every this many frames
    progress_bar: bool = True  # progress: a tqdm bar on a terminal, else a plain log line every 30 s

    def validate(self, prefix: str = "logger") -> None:
        choice(join(prefix, "backend"), self.backend, LOGGER_BACKENDS)
        choice(join(prefix, "mode"), self.mode, WANDB_MODES)
        integer(join(prefix, "interval_frames"), self.interval_frames, 1)


@dataclass
class CheckpointConfig:
    """``checkpoints/last.pt`` and ``best.pt`` in the run dir, written atomically."""

    enabled: bool = True  # write checkpoints
    interval_frames: int = 20_000  # [frames] write last.pt about every this many frames (and at the end)
    interval_seconds: float = 120.0  # [s] also write last.pt when this much wall-clock time has passed since the last one

    def validate(self, prefix: str = "checkpoint") -> None:
        integer(join(prefix, "interval_frames"), self.interval_frames, 1)
        positive(join(prefix, "interval_seconds"), self.interval_seconds, unit="[s]")


@dataclass
class TrainConfig:
    """``python -m buv.train``: everything a training run needs (Hydra's primary config)."""

    num_threads: int = 1  # torch intra-op threads, applied first (>1 on a busy 2-core box: MKL ~1000x slower)
    seed: int = 0  # seeds torch, the envs, the policy's schedules
    total_frames: int = 180_000  # [frames] vehicle control steps to collect in all (Algorithm 1's M x T x N)
    num_envs: int = 16  # N: vehicles simulated in parallel (one batched env)
    device: str = "cpu"  # torch device of envs, nets and buffer
    resume: str | None = None  # a run dir (or .pt) to continue from; output goes to that run dir
    algo: AlgoConfig = field(default_factory=ALGORITHMS[DEFAULT].config)  # the entry's own dataclass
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
    def first_update_frames(self) -> int:
        """The frame count (a whole number of batches) after which the first update runs."""
        fpb = self.collector.frames_per_batch
        return fpb * max(self.collector.init_frames // fpb + 1, -(-self.algo.batch_size // fpb))

    @property
    def updates_per_batch(self) -> int:
        return max(1, round(self.collector.utd_ratio * self.collector.frames_per_batch))

    @property
    def total_updates(self) -> int:
        """The gradient updates of the whole run: ``updates_per_batch`` after each batch from the
        one that ends at ``first_update_frames`` to the one that reaches ``total_frames``."""
        fpb = self.collector.frames_per_batch
        batches = -(-self.total_frames // fpb) - self.first_update_frames // fpb + 1
        return max(0, batches) * self.updates_per_batch

    def validate(self) -> None:
        """Each section under its own key, then what ties sections together, then the one
        check that computes with torch (the starts see the target): a config error of the
        first two kinds answers without importing torch."""
        integer("num_threads", self.num_threads, 1)
        integer("total_frames", self.total_frames, 1)
        integer("num_envs", self.num_envs, 1)
        check("device", self.device, bool(DEVICES.match(self.device)),
              "cpu, cuda, cuda:<i> or mps")
        get_algorithm(self.algo.name).check(self.algo, "algo")  # of the entry algo.name names
        for key in ("model", "target_update", "exploration", "supervision", "pid",
                    "replay", "collector", "eval", "logger", "checkpoint"):
            getattr(self, key).validate(key)
        self.env.validate("env", view=False)
        fpb = self.collector.frames_per_batch
        check("collector.frames_per_batch", fpb, fpb % self.num_envs == 0,
              f"a multiple of num_envs={self.num_envs}")
        check("replay.size", self.replay.size, self.replay.size >= self.algo.batch_size,
              f">= algo.batch_size={self.algo.batch_size} (a batch is drawn from the buffer)")
        first = self.first_update_frames
        collected = -(-self.total_frames // fpb) * fpb
        check("total_frames", self.total_frames, collected >= first,
              f">= {first - fpb + 1}: the first gradient update comes after the batch that ends "
              f"at {first} frames (more than collector.init_frames={self.collector.init_frames} "
              f"and at least algo.batch_size={self.algo.batch_size} transitions, in batches of "
              f"collector.frames_per_batch={fpb})")
        residual = self.env.residual.enabled
        check("supervision.enabled", self.supervision.enabled, not (residual and self.supervision.enabled),
              "false with env.residual.enabled=true (the env adds the PID's command to every "
              "action: supervision=none)")
        check("collector.init_policy", self.collector.init_policy,
              not (residual and self.init_policy == "pid"),
              "random or auto with env.residual.enabled=true (the PID's action as the correction "
              "would double it)")
        self.env.validate_view("env")


# --- loading ------------------------------------------------------------------------------------
def _check_known_keys(node: DictConfig, schema: DictConfig, prefix: str = "") -> None:
    """Every key of ``node`` exists in the schema: Hydra's ``+key=value`` adds keys to a composed
    structured config, and the merge below would silently drop them (``+total_frame=100``)."""
    for key in node.keys():
        if key == "hydra" and not prefix:
            continue
        full = join(prefix, str(key))
        if key not in schema:
            near = difflib.get_close_matches(str(key), [str(k) for k in schema.keys()], n=1)
            hint = f" (did you mean {join(prefix, near[0])}?)" if near else ""
            raise ConfigError(f"{full}: no such key in the training config{hint}; "
                              f"the keys under {prefix or 'the root'} are "
                              f"{', '.join(str(k) for k in schema.keys())}")
        sub, sub_schema = node._get_node(key), schema._get_node(key)
        if (isinstance(sub, DictConfig) and isinstance(sub_schema, DictConfig)
                and not sub._is_missing() and not sub._is_none()
                and is_dataclass(OmegaConf.get_type(sub_schema))):
            _check_known_keys(sub, sub_schema, full)


def load_config(cfg: DictConfig | Mapping[str, Any] | TrainConfig | None = None) -> TrainConfig:
    """Merge ``cfg`` (Hydra's composed config, a plain mapping, or a ``TrainConfig``) onto the
    schema, convert to dataclasses and validate. Wrong keys, types and values raise
    ``ConfigError`` naming the key. Hydra's own ``hydra`` node, if present, is ignored. The
    ``algo`` section is typed by the config dataclass of the entry its ``name`` names."""
    try:
        if isinstance(cfg, TrainConfig):  # as plain values: the schema's merge checks their types
            node = OmegaConf.create(dataclasses.asdict(cfg))
        elif cfg is not None:
            node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))
            node = OmegaConf.masked_copy(node, [k for k in node.keys() if k != "hydra"]) \
                if "hydra" in node else node
        else:
            node = OmegaConf.create({})
        name = OmegaConf.select(node, "algo.name", default=DEFAULT)
        entry = get_algorithm(name)
        typed = OmegaConf.get_type(node.algo) if isinstance(node.get("algo"), DictConfig) else None
        check("algo.name", name, typed in (None, dict) or typed is entry.config,  # algo=a algo.name=b
              f"the algorithm whose config this is, a {getattr(typed, '__name__', typed)} "
              f"(choose the algorithm with algo={name}, which brings its "
              f"{entry.config.__name__})")
        schema = _schema(entry.name)
        _check_known_keys(node, schema)
        merged = OmegaConf.merge(schema, node)
        out: TrainConfig = OmegaConf.to_object(merged)
        size = out.env.observation.size  # the networks take what the env observes
        check("model.obs_dim", out.model.obs_dim, out.model.obs_dim in (ModelConfig.obs_dim, size),
              f"{size}, the size of env.observation (set from it: leave model.obs_dim unset)")
        out.model.obs_dim = size
    except OmegaConfBaseException as err:
        key = getattr(err, "full_key", None)
        head = str(err).splitlines()[0]
        raise ConfigError(f"{key}: {head}" if key else head) from err
    out.validate()
    return out


@functools.cache
def _schema(algo: str) -> DictConfig:
    """The typed schema with ``algo`` typed by that entry's dataclass, built once per process per
    algorithm (``OmegaConf.merge`` copies its first argument, so the one instance is never
    changed); building it was most of a config's check."""
    schema = OmegaConf.structured(TrainConfig)
    schema.algo = OmegaConf.structured(get_algorithm(algo).config)
    return schema


def to_container(cfg: TrainConfig) -> dict:
    """The config as plain dicts (for logging, hashing, saving)."""
    # from plain values: a structured copy of the whole schema was a fifth of a short run's time
    return OmegaConf.to_container(OmegaConf.create(dataclasses.asdict(cfg)), resolve=True)


def schema_defaults(algo: str | None = None) -> dict:
    """The schema's own defaults (the dataclasses'; the ``algo`` section of ``algo``, else of the
    default algorithm) as plain dicts: the value an option has for a run written before the
    option existed, since an option's default is the behaviour there was before it (a resumed
    run's check, ``buv.report``'s grouping)."""
    return to_container(load_config(None if algo is None else {"algo": {"name": algo}}))


def register_configs() -> None:
    """Store the schema behind ``buv/conf/config.yaml`` (whose defaults list starts with
    ``train_schema``): every group file then merges into a typed node, so that a typo'd key or a
    wrong type fails while Hydra composes, naming the key. Each registered algorithm's config is
    stored as ``schema/algo/<name>``, which its ``buv/conf/algo/<name>.yaml`` extends (its defaults
    list), so each ``algo`` option is typed by its own dataclass; the primary schema types
    ``algo`` by their common base, which every one of them extends. (Outside the ``algo`` group,
    so that ``algo=`` offers only the YAML options.)"""
    cs = ConfigStore.instance()
    node = OmegaConf.structured(TrainConfig)
    node.algo = OmegaConf.structured(AlgoConfig)
    cs.store(name="train_schema", node=node)
    for algo in ALGORITHMS.values():
        cs.store(group="schema/algo", name=algo.name, node=algo.config)
    # buv-train --help (buv/conf/hydra/help/train.yaml) lists the algorithms, padded to the column
    # of the line's description (buv.conf: the fast --help of buv.cli resolves it the same way)
    from buv.conf import algorithms_column

    OmegaConf.register_new_resolver("buv.algorithms", algorithms_column, replace=True)


register_configs()

__all__ = ["CheckpointConfig", "CollectorConfig", "ConfigError", "EvalConfig", "LoggerConfig",
           "TrainConfig", "load_config", "register_configs", "to_container"]
