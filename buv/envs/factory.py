"""``make_env``: the batched env with the MDP transforms composed -- the thing a user trains on."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from omegaconf import DictConfig
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import Compose, RewardSum, Transform, TransformedEnv

from buv.envs.config import EnvConfig, env_config
from buv.envs.tracking import BUVTrackingEnv, merge_rows
from buv.seeding import RunSeeds
from buv.transforms import (
    ControlDisturbance,
    GompertzShaping,
    RandomPush,
    ResidualPID,
    StateDisturbance,
    TrackingMetrics,
    TrackingReward,
    TrackingState,
)


def _stream(seed: int | None, name: str) -> int | None:
    return None if seed is None else RunSeeds(int(seed)).seed(name)


def mdp_transforms(cfg: EnvConfig, seed: int | None = None) -> list[Transform]:
    """The transforms of the paper's MDP, in the order they must run (see each docstring):
    reward on the true state, then the state disturbance, then the observation; on the action
    side the residual PID acts first (``env.residual``: the agent's action is a correction to
    it), then the shaping, then the control disturbance, then pushes. Each disturbance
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
    if cfg.residual.enabled:  # last, so it acts first: the shaping acts on the PID + correction
        ts.append(ResidualPID(cfg.residual, cfg.sim.control_dt, p_c))
    ts.append(RewardSum(in_keys=["reward"], out_keys=["episode_reward"]))
    return ts


class _EpisodeSum:
    """TorchRL's ``RewardSum`` (one reward key) on plain mappings of tensors, for the fused step:
    the same sum at a step, zero at a reset (the reset's merge keeps the rows not reset)."""

    def __init__(self, t: RewardSum):
        self.in_key, self.out_key = t.in_keys[0], t.out_keys[0]
        spec = t.parent.full_reward_spec[self.in_key]
        self.shape, self.dtype, self.device = spec.shape, spec.dtype, spec.device
        self.mdp_prev_keys = (self.out_key,)

    def mdp_step(self, prev, nxt) -> dict[str, torch.Tensor]:
        prev_reward = prev.get(self.out_key, None)
        return {self.out_key: (0.0 if prev_reward is None else prev_reward) + nxt.get(self.in_key)}

    def mdp_reset(self, nxt) -> dict[str, torch.Tensor]:
        return {self.out_key: torch.zeros(self.shape, dtype=self.dtype, device=self.device)}


def _mdp_part(t: Transform):
    """``t`` as a part of the fused step (an object with ``mdp_prev_keys``, ``mdp_step`` and
    ``mdp_reset``), or None when it must run through TorchRL's transform calls: only parts with no
    action (inverse) side fuse."""
    if getattr(t, "in_keys_inv", None) or getattr(t, "out_keys_inv", None):
        return None
    if hasattr(t, "mdp_step"):
        return t
    if (type(t) is RewardSum and len(t.in_keys) == 1 and isinstance(t.in_keys[0], str)
            and isinstance(t.out_keys[0], str) and t.reset_keys == ["_reset"]):
        return _EpisodeSum(t)
    return None


class FusedMDP:
    """The leading transforms of a ``TrackingEnv`` that fuse, as two functions on dicts of
    tensors: ``step(prev, nxt)`` (``prev``: the entries of the step's input they read, ``nxt``: the
    base env's step entries) and ``reset(nxt)``. Each part runs its own ``mdp_step`` /
    ``mdp_reset`` in the Compose's order, so the arithmetic is the transforms' own; the gain is
    one tensordict per call instead of a tensordict operation per entry per transform. The base
    env runs them right after its own entries (``BUVTrackingEnv.set_post``): with ``sim.compile``
    the observation and the transforms are one compiled graph per step and per reset."""

    def __init__(self, parts: list):
        self.parts = parts
        self.prev_keys = tuple(dict.fromkeys(k for p in parts for k in p.mdp_prev_keys))

    def step(self, prev: dict, nxt: dict) -> dict:
        out = dict(nxt)
        for p in self.parts:
            out.update(p.mdp_step(prev, out))
        return out

    def reset(self, nxt: dict) -> dict:
        out = dict(nxt)
        for p in self.parts:
            out.update(p.mdp_reset(out))
        return out


class TrackingEnv(TransformedEnv):
    """The ``TransformedEnv`` that ``make_env`` returns.

    Its leading transforms that fuse (``FusedMDP``: the default stack's ``TrackingReward``,
    ``TrackingMetrics``, ``TrackingState`` and ``RewardSum`` all do; a disturbance or an action
    transform ends the run) are applied in one pass over the base env's entries, and the
    tensordict is built once; the transforms after them run through TorchRL's calls as usual. A
    step with a ``"next"`` preset or a ``"_step"`` mask, and a reset with keyword arguments, take
    TorchRL's generic path. ``fused=False`` (``make_env(fused=False)``) takes it always.

    A partial reset merges the reset vehicles' rows into the running tensordict with one
    ``torch.where`` per entry (``merge_rows``) -- what TorchRL's generic merge
    (``TensorDict.where(..., pad=0)``) computes, without its per-key bookkeeping; in
    ``maybe_reset`` (the collector's and ``rollout``'s call) the base env's reset computes the
    new rows and merges them in one call, under ``torch.compile`` one graph with the
    observation. At large N a few vehicles end on almost every step, so this merge runs on almost
    every step."""

    _fused: FusedMDP | None = None
    _suffix: tuple = ()
    _fused_over: tuple = ()  # the transforms the fused step was built from

    def fuse(self, enabled: bool = True) -> TrackingEnv:
        """(Re)build the fused step from the current transforms; a step or reset rebuilds it
        itself when the transforms changed since (``append_transform`` and the like)."""
        self._fused, self._suffix, self._fused_over = None, (), ()
        if not isinstance(self.base_env, BUVTrackingEnv):
            return self
        self.base_env.set_post(None)
        if not enabled:
            return self
        ts = list(self.transform) if isinstance(self.transform, Compose) else [self.transform]
        self._fused_over = tuple(ts)
        parts = []
        for t in ts:
            part = _mdp_part(t)
            if part is None:
                break
            parts.append(part)
        if parts:
            self._fused = fused = FusedMDP(parts)
            self._suffix = tuple(ts[len(parts):])
            self.base_env.set_post(fused.step, fused.reset)
        return self

    def _current_fused(self) -> FusedMDP | None:
        if self._fused is not None:
            ts = self.transform
            if len(ts) != len(self._fused_over) or any(
                    a is not b for a, b in zip(ts, self._fused_over, strict=True)):
                self.fuse()
        return self._fused

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        fused = self._current_fused()
        if fused is None or "next" in tensordict.keys() or "_step" in tensordict.keys():
            return super()._step(tensordict)
        tensordict_in = tensordict
        if self._suffix:  # Compose.inv, less the fused parts (which have no inverse)
            tensordict_in = tensordict.clone(False)
            for t in reversed(self._suffix):
                tensordict_in = t._inv_call(tensordict_in)
        prev = {k: v for k in fused.prev_keys if (v := tensordict_in.get(k, None)) is not None}
        nxt = self.base_env.step_entries(tensordict_in.get("action"),
                                         tensordict_in.get("external_wrench", None), prev)
        # The base env writes every done entry at its spec's shape: no _complete_done needed.
        next_tensordict = TensorDict(nxt, batch_size=self.batch_size, device=self.device)
        for t in self._suffix:
            next_tensordict = t._step(tensordict_in, next_tensordict)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs):
        fused = self._current_fused()
        if fused is None or kwargs:
            return super()._reset(tensordict, **kwargs)
        if tensordict is not None and self._suffix:  # what TransformedEnv._reset hands on
            state_keys = list(self.state_spec.keys(True, True))
            tensordict = tensordict.select(*self.reset_keys, *state_keys, strict=False)
        for t in reversed(self._suffix):
            tensordict = t._reset_env_preprocess(tensordict)
        mask = None if tensordict is None else tensordict.get("_reset", None)
        tensordict_reset = TensorDict(self.base_env.reset_entries(mask, post=True),
                                      batch_size=self.batch_size, device=self.device)
        if self._suffix:
            if tensordict is None:
                tensordict = tensordict_reset.empty()
            for t in self._suffix:
                tensordict_reset = t._reset(tensordict, tensordict_reset)
        return tensordict_reset

    def maybe_reset(self, tensordict: TensorDictBase) -> TensorDictBase:
        """TorchRL's ``maybe_reset`` (reset where done, keep the other rows), with the fused
        step's reset computing the new rows and merging them into ``tensordict``'s in one call
        (``BUVTrackingEnv.reset_entries(prev=...)``: one compiled graph with ``sim.compile``).
        A reset of every vehicle, transforms after the fused ones or nested entries take
        TorchRL's path (``reset``, then ``_reset_proc_data``'s merge)."""
        fused = self._current_fused()
        if (fused is None or self._suffix or type(tensordict) is not TensorDict
                or self.reset_keys != ["_reset"]):
            return super().maybe_reset(tensordict)
        if not self.any_done(tensordict):
            return tensordict
        reset = tensordict.get("_reset").reshape(self.batch_size)
        prev = {k: v for k, v in tensordict.items() if k != "_reset"}
        if bool(reset.all()) or any(isinstance(v, TensorDictBase) for v in prev.values()):
            return self.reset(tensordict, select_reset_only=True)  # TorchRL's, "_reset" set
        return TensorDict(self.base_env.reset_entries(reset, post=True, prev=prev),
                          batch_size=self.batch_size, device=self.device)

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
    has is zero on the other side's rows; ``merge_rows`` for the tensors)."""
    if bool(reset.all()):
        return td.update(td_reset)
    old, new = {}, {}
    for key in list(td.keys()):
        val, other = td._get_str(key, None), td_reset._get_str(key, None)
        if isinstance(val, TensorDictBase) or isinstance(other, TensorDictBase):
            val = val.where(~reset, other=val.empty() if other is None else other, pad=0)
            td._set_str(key, val, inplace=False, validated=True)
        else:
            old[key] = val
            if other is not None:
                new[key] = other
    for key in td_reset.keys():
        if key not in td.keys():
            val = td_reset._get_str(key, None)
            if isinstance(val, TensorDictBase):
                td._set_str(key, val.where(reset, other=val.empty(), pad=0), inplace=False,
                            validated=True)
            else:
                new[key] = val
    for key, val in merge_rows(reset, new, old).items():
        td._set_str(key, val, inplace=False, validated=True)
    return td


def make_env(num_envs: int = 1, *, cfg: EnvConfig | Mapping | DictConfig | None = None,
             device: torch.device | str = "cpu", seed: int | None = None,
             transforms: Sequence[Transform] = (), fused: bool = True,
             **overrides) -> TransformedEnv:
    """The batched BUV tracking env with the MDP transforms composed.

    ``make_env(16, task={"target": {"kind": "line"}}, shaping={"gompertz": True}, seed=0)``.
    Extra ``transforms`` (e.g. the PID's state primer) are appended after the MDP ones.
    ``seed`` is the root of the env's random streams (``buv.seeding``): the plant's ("env") and
    one per disturbance; None leaves them to torch's global generator.
    ``fused`` runs the leading MDP transforms as one pass (``TrackingEnv``; under
    ``torch.compile`` when ``sim.compile`` is on); ``fused=False`` runs each through TorchRL.
    """
    ec = env_config(cfg, **overrides)
    base = BUVTrackingEnv(ec.sim, ec.task, num_envs=num_envs, device=device,
                          seed=_stream(seed, "env"))
    env = TrackingEnv(base, Compose(*mdp_transforms(ec, seed), *transforms))
    env.fuse(fused)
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
