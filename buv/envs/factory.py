"""``make_env``: the batched env with the MDP transforms composed -- the thing a user trains on."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Mapping, Sequence
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import Compose, RewardSum, Transform, TransformedEnv

from buv.envs.config import EnvConfig
from buv.envs.tracking import BUVTrackingEnv
from buv.seeding import RunSeeds
from buv.transforms import (
    ControlDisturbance,
    GompertzShaping,
    RandomPush,
    StateDisturbance,
    TrackingMetrics,
    TrackingReward,
    TrackingState,
)
from buv.validation import ConfigError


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
    if key is not None:
        if len(_CHECKED) >= 64:
            _CHECKED.pop(next(iter(_CHECKED)))
        _CHECKED[key] = copy.deepcopy(out)
    return out


_CHECKED: dict[bytes, EnvConfig] = {}


def _value_key(cfg, overrides: dict) -> bytes | None:
    if isinstance(cfg, DictConfig):
        return None
    try:
        return pickle.dumps((cfg, overrides))
    except Exception:  # a value pickle cannot hold: checked each time
        return None


def _stream(seed: int | None, name: str) -> int | None:
    return None if seed is None else RunSeeds(int(seed)).seed(name)


def mdp_transforms(cfg: EnvConfig, seed: int | None = None) -> list[Transform]:
    """The transforms of the paper's MDP, in the order they must run (see each docstring):
    reward on the true state, then the state disturbance, then the observation; on the action
    side the shaping acts first, then the control disturbance, then pushes. Each disturbance
    draws from its own stream of ``seed`` (``buv.seeding``; its ``stream`` attribute names it)."""
    task = cfg.task
    p_c, tol = task.workspace_center, task.tolerance
    d = cfg.disturbance
    ts: list[Transform] = [TrackingReward(p_c, cfg.reward), TrackingMetrics()]
    if d.state.enabled:
        ts.append(StateDisturbance(d.state, seed=_stream(seed, StateDisturbance.stream)))
    ts.append(TrackingState(p_c, tol, cfg.observation))
    if d.push.enabled:
        ts.append(RandomPush(d.push, seed=_stream(seed, RandomPush.stream)))
    # Inverse (action) transforms run from the end of the list to its start.
    if d.control.enabled:
        ts.append(ControlDisturbance(d.control, seed=_stream(seed, ControlDisturbance.stream)))
    if cfg.shaping.gompertz:
        ts.append(GompertzShaping(cfg.shaping))
    ts.append(RewardSum(in_keys=["reward"], out_keys=["episode_reward"]))
    return ts


class TrackingEnv(TransformedEnv):
    """The ``TransformedEnv`` that ``make_env`` returns. A partial reset merges the reset
    vehicles' rows into the running tensordict with one ``torch.where`` per entry -- what TorchRL's
    generic merge (``TensorDict.where(..., pad=0)``) computes, without its per-key bookkeeping. At
    large N a few vehicles end on almost every step, so this merge runs on almost every step."""

    def _reset_proc_data(self, tensordict, tensordict_reset):
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if (reset is None or self.reset_keys != ["_reset"] or type(tensordict) is not TensorDict
                or type(tensordict_reset) is not TensorDict):
            return super()._reset_proc_data(tensordict, tensordict_reset)
        self._reset_check_done(tensordict, tensordict_reset)
        del tensordict["_reset"]
        return merge_reset_rows(tensordict, tensordict_reset, reset.reshape(tensordict.batch_size))


def merge_reset_rows(td: TensorDict, td_reset: TensorDictBase, reset: torch.Tensor) -> TensorDict:
    """``td`` with the rows where ``reset`` [*batch] holds taken from ``td_reset``, in place of
    ``td``'s entries (``td.where(~reset, other=td_reset, out=td, pad=0)``: an entry only one side
    has is zero on the other side's rows)."""
    if bool(reset.all()):
        return td.update(td_reset)
    nd = reset.ndim
    missing = set(td_reset.keys())
    for key in list(td.keys()):
        old, new = td._get_str(key, None), td_reset._get_str(key, None)
        missing.discard(key)
        if isinstance(old, TensorDictBase) or isinstance(new, TensorDictBase):
            val = old.where(~reset, other=old.empty() if new is None else new, pad=0)
        else:
            cond = reset.reshape(*reset.shape, *(1,) * (old.ndim - nd))
            val = old.masked_fill(cond, 0) if new is None else torch.where(cond, new, old)
        td._set_str(key, val, inplace=False, validated=True)
    for key in missing:
        new = td_reset._get_str(key, None)
        if isinstance(new, TensorDictBase):
            val = new.where(reset, other=new.empty(), pad=0)
        else:
            val = new.masked_fill(~reset.reshape(*reset.shape, *(1,) * (new.ndim - nd)), 0)
        td._set_str(key, val, inplace=False, validated=True)
    return td


def make_env(num_envs: int = 1, *, cfg: EnvConfig | Mapping | DictConfig | None = None,
             device: torch.device | str = "cpu", seed: int | None = None,
             transforms: Sequence[Transform] = (), **overrides) -> TransformedEnv:
    """The batched BUV tracking env with the MDP transforms composed.

    ``make_env(16, task={"target": {"kind": "line"}}, shaping={"gompertz": True}, seed=0)``.
    Extra ``transforms`` (e.g. the PID's state primer) are appended after the MDP ones.
    ``seed`` is the root of the env's random streams (``buv.seeding``): the plant's ("env") and
    one per disturbance; None leaves them to torch's global generator.
    """
    ec = env_config(cfg, **overrides)
    base = BUVTrackingEnv(ec.sim, ec.task, num_envs=num_envs, device=device,
                          seed=_stream(seed, "env"))
    env = TrackingEnv(base, Compose(*mdp_transforms(ec, seed), *transforms))
    env.env_config = ec
    return env


def seed_env(env: TransformedEnv, seed: int) -> None:
    """Re-seed every random stream of a ``make_env`` env from ``seed``, as ``make_env(seed=seed)``
    does: the plant's and each disturbance's (``TransformedEnv.set_seed`` reaches only the base
    env). The next reset then replays the episodes of a fresh ``make_env(seed=seed)``."""
    env.base_env.set_seed(_stream(seed, "env"), static_seed=True)
    for t in env.transform:
        if getattr(t, "stream", None):
            t.clock.generator.manual_seed(_stream(seed, t.stream))
