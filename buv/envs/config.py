"""The env's part of the training schema (``EnvConfig``: the simulator, the task and the MDP
transforms' sections) and ``env_config``, which builds and checks one, apart from the env so that
``buv.config`` and the scenarios are built without torch."""

from __future__ import annotations

import copy
import dataclasses
import functools
import pickle
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig, OmegaConf

from buv.envs.task import TaskConfig, check_starts_in_view
from buv.sim.params import SimConfig
from buv.transforms.config import (
    DisturbanceConfig,
    ObservationConfig,
    ResidualConfig,
    RewardConfig,
    ShapingConfig,
)
from buv.validation import ConfigError, join


@dataclass
class EnvConfig:
    """Everything that defines the environment a policy sees (Hydra: ``env.*``)."""

    sim: SimConfig = field(default_factory=SimConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    shaping: ShapingConfig = field(default_factory=ShapingConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    residual: ResidualConfig = field(default_factory=ResidualConfig)

    def validate(self, prefix: str = "", *, view: bool = True) -> None:
        """Every section (keys under ``prefix``: "" for ``make_env``'s keyword arguments, "env"
        in the training config), the plant's RK4 stability with the pushes it will get, then
        (``view``) that the starts see the target. The last check is the only one that computes
        with torch: ``TrainConfig.validate`` runs it after its cross-section checks, so that a
        config error there answers without importing torch."""
        self.task.validate(join(prefix, "task"))
        self.observation.validate(join(prefix, "observation"))
        self.reward.validate(join(prefix, "reward"))
        self.shaping.validate(join(prefix, "shaping"))
        self.disturbance.validate(join(prefix, "disturbance"))
        self.residual.validate(join(prefix, "residual"))
        push = self.disturbance.push
        self.sim.validate(join(prefix, "sim"), *((push.force, push.moment) if push.enabled
                                                 else (0.0, 0.0)))
        if view:
            self.validate_view(prefix)

    def validate_view(self, prefix: str = "") -> None:
        check_starts_in_view(self.task.start, self.sim.camera, join(prefix, "task.start"))


def controller_env(cfg: EnvConfig) -> EnvConfig:
    """The env a complete controller (the PID baseline) runs in: ``cfg`` without the residual
    action space, whose PID would add its command to the controller's own."""
    if not cfg.residual.enabled:
        return cfg
    out = copy.deepcopy(cfg)
    out.residual.enabled = False
    return out


def _dotted_to_nested(overrides: Mapping[str, Any]) -> dict:
    """``{"task.max_steps": 3, "task": {"lost_time": 1.0}}`` -> one nested dict, deep-merged (a
    nested value and a dotted sibling under the same section both survive)."""
    nested: dict = {}

    def put(node: dict, parts: list[str], value: Any) -> None:
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ValueError(f"override {'.'.join(parts)!r} conflicts with a value at {p!r}")
        last = parts[-1]
        if isinstance(value, Mapping):
            for k, v in value.items():
                put(node.setdefault(last, {}), str(k).split("."), v)
        else:
            node[last] = value

    for key, value in overrides.items():
        put(nested, key.replace("__", ".").split("."), value)
    return nested


def env_config(cfg: EnvConfig | Mapping | DictConfig | None = None, **overrides) -> EnvConfig:
    """An ``EnvConfig`` from defaults, an optional base config and overrides given as nested
    dicts (``task={"max_steps": 100}``) or dotted keys (``**{"task.max_steps": 100}``, or
    ``task__max_steps=100``). Unknown keys and wrong types fail here, naming the key."""
    # OmegaConf's structured merge is most of a short run's start-up and a run asks for the same
    # config several times (the training, validation and test envs): a checked config is kept by
    # its value (pickled: every field, its type and its full contents), each caller gets a copy
    key = _value_key(cfg, overrides)
    if key is not None and key in _CHECKED:
        return copy.deepcopy(_CHECKED[key])
    parts = [_schema()]
    if cfg is not None:  # a dataclass as plain values: the schema's merge checks their types
        parts.append(OmegaConf.create(dataclasses.asdict(cfg)) if isinstance(cfg, EnvConfig)
                     else cfg)
    if overrides:
        parts.append(OmegaConf.create(_dotted_to_nested(overrides)))
    try:
        merged = OmegaConf.merge(*parts)
    except Exception as err:  # omegaconf's errors name the full key
        raise ConfigError(f"invalid env config: {err}") from err
    out: EnvConfig = OmegaConf.to_object(merged)
    out.validate()
    if key is not None:
        if len(_CHECKED) >= 64:
            _CHECKED.pop(next(iter(_CHECKED)))
        _CHECKED[key] = copy.deepcopy(out)
    return out


_CHECKED: dict[bytes, EnvConfig] = {}


@functools.cache
def _schema() -> DictConfig:
    """The typed schema, built once per process (``OmegaConf.merge`` copies its first argument,
    so the one instance is never changed); building it was a third of an unseen config's check."""
    return OmegaConf.structured(EnvConfig)


def _value_key(cfg, overrides: dict) -> bytes | None:
    if isinstance(cfg, DictConfig):
        return None
    try:
        return pickle.dumps((cfg, overrides))
    except Exception:  # a value pickle cannot hold: checked each time
        return None


__all__ = ["EnvConfig", "controller_env", "env_config"]
