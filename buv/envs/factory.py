"""``make_env``: the batched env with the MDP transforms composed -- the thing a user trains on."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import Compose, RewardSum, Transform, TransformedEnv

from buv.envs.task import TaskConfig
from buv.envs.tracking import BUVTrackingEnv
from buv.sim.params import SimConfig
from buv.transforms import (
    ControlDisturbance,
    DisturbanceConfig,
    GompertzShaping,
    ObservationConfig,
    RandomPush,
    RewardConfig,
    ShapingConfig,
    StateDisturbance,
    TrackingMetrics,
    TrackingReward,
    TrackingState,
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

    def validate(self, prefix: str = "") -> None:
        """Every section (keys under ``prefix``: "" for ``make_env``'s keyword arguments, "env"
        in the training config), then the plant's RK4 stability with the pushes it will get."""
        self.task.validate(join(prefix, "task"))
        self.observation.validate(join(prefix, "observation"))
        self.reward.validate(join(prefix, "reward"))
        self.shaping.validate(join(prefix, "shaping"))
        self.disturbance.validate(join(prefix, "disturbance"))
        push = self.disturbance.push
        self.sim.validate(join(prefix, "sim"), *((push.force, push.moment) if push.enabled
                                                 else (0.0, 0.0)))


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
    schema = OmegaConf.structured(EnvConfig)
    parts = [schema]
    if cfg is not None:
        parts.append(OmegaConf.structured(cfg) if isinstance(cfg, EnvConfig) else cfg)
    if overrides:
        parts.append(OmegaConf.create(_dotted_to_nested(overrides)))
    try:
        merged = OmegaConf.merge(*parts)
    except Exception as err:  # omegaconf's errors name the full key
        raise ConfigError(f"invalid env config: {err}") from err
    out: EnvConfig = OmegaConf.to_object(merged)
    out.validate()
    return out


def mdp_transforms(cfg: EnvConfig, seed: int | None = None) -> list[Transform]:
    """The transforms of the paper's MDP, in the order they must run (see each docstring):
    reward on the true state, then the state disturbance, then the observation; on the action
    side the shaping acts first, then the control disturbance, then pushes."""
    task = cfg.task
    p_c = tuple(v / 1000.0 for v in task.workspace_center_mm)
    tol = task.tolerance_mm / 1000.0
    base = 0 if seed is None else int(seed)
    d = cfg.disturbance
    ts: list[Transform] = [TrackingReward(p_c, cfg.reward), TrackingMetrics()]
    if d.state.enabled:
        ts.append(StateDisturbance(d.state, seed=base + 1))
    ts.append(TrackingState(p_c, tol, cfg.observation))
    if d.push.enabled:
        ts.append(RandomPush(d.push, seed=base + 3))
    # Inverse (action) transforms run from the end of the list to its start.
    if d.control.enabled:
        ts.append(ControlDisturbance(d.control, seed=base + 2))
    if cfg.shaping.gompertz:
        ts.append(GompertzShaping(cfg.shaping))
    ts.append(RewardSum(in_keys=["reward"], out_keys=["episode_reward"]))
    return ts


def make_env(num_envs: int = 1, *, cfg: EnvConfig | Mapping | DictConfig | None = None,
             device: torch.device | str = "cpu", seed: int | None = None,
             transforms: Sequence[Transform] = (), **overrides) -> TransformedEnv:
    """The batched BUV tracking env with the MDP transforms composed.

    ``make_env(16, task={"target": {"kind": "line"}}, shaping={"gompertz": True}, seed=0)``.
    Extra ``transforms`` (e.g. the PID's state primer) are appended after the MDP ones.
    """
    ec = env_config(cfg, **overrides)
    base = BUVTrackingEnv(ec.sim, ec.task, num_envs=num_envs, device=device, seed=seed)
    env = TransformedEnv(base, Compose(*mdp_transforms(ec, seed), *transforms))
    env.env_config = ec
    return env
