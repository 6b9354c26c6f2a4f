"""``buv.load_policy``: a trained policy back from its checkpoint, ready to act.

    policy = buv.load_policy("runs/2025-01-01/12-00-00")          # the run's best.pt
    policy = buv.load_policy("runs/.../checkpoints/last.pt")       # a .pt file alone is enough
    action = policy(observation)     # [..., policy.config.env.observation.size] -> [..., 2] in [-1, 1]
    td = policy(env.reset())                                       # or a TensorDict: writes "action"
    action = policy.predict(obs)     # numpy in, numpy out: [size] -> [2], [B, size] -> [B, 2]

The policy acts under ``torch.inference_mode()``: what it returns needs no gradient
(``policy(torch.as_tensor(obs)).numpy()`` works), and is an inference tensor (to change one in
place outside inference mode, ``.clone()`` it first). ``predict`` is Stable-Baselines3's call,
except that it returns the action alone, not SB3's ``(action, state)`` pair: the policy keeps no
state (with ``env.observation.history``, the observation carries the past frames).

An observation is a tensor (or a numpy array, answered with one) of any real dtype, in the
dtype it came in (computed in float32), shaped ``[size]`` or ``[..., size]`` (``size = policy.config.env.observation.size``, 6 for eq. 5); another last dimension,
a non-real dtype or a NaN/inf raises ``ValueError`` (a NaN observation would give a NaN action).

The checkpoint is untrusted input: it is read with ``torch.load(weights_only=True)`` and checked by
``buv.training.checkpoint.load_checkpoint``. The training loop stores its resolved config in every
checkpoint (key ``config``), so the ``.pt`` alone rebuilds the actor (algorithm, network sizes) and
says in which env it was trained (``policy.config.env``); a checkpoint written before that key
existed falls back on the run dir's ``.hydra/config.yaml``.

``deterministic=True`` (the default) makes the policy act deterministically whatever the caller's
exploration context: DDPG and TD3 are deterministic anyway, SAC returns ``tanh(loc)`` (the mode of
its TanhNormal) instead of sampling. ``deterministic=False`` samples SAC's actions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from buv.validation import PolicyLoadError

__all__ = ["PolicyLoadError", "TrainedPolicy", "load_policy", "resolve_policy_file"]


INT_DTYPES = (torch.uint8, torch.int8, torch.int16, torch.int32, torch.int64)


class TrainedPolicy(TensorDictModuleBase):
    """A trained actor: ``observation`` -> ``action`` (a tensor, or a TensorDict written in place).

    Attributes: ``actor`` (the TorchRL module of its algorithm entry's ``make_actor``), ``config`` (the run's
    ``buv.config.TrainConfig``), ``deterministic``, ``info`` (checkpoint file, run dir, frames,
    the training evaluation stored with it).
    """

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, actor: TensorDictModuleBase, config, deterministic: bool = True,
                 info: dict[str, Any] | None = None):
        super().__init__()
        self.actor = actor
        self.config = config
        self.deterministic = bool(deterministic)
        self.info = dict(info or {})
        # eq. 5's state (6), or the k stacked frames and previous command of env.observation
        self.obs_dim = int(config.env.observation.size)

    def forward(self, x: TensorDictBase | torch.Tensor) -> TensorDictBase | torch.Tensor:
        with torch.inference_mode():
            return self._forward(x)

    def _forward(self, x):
        if isinstance(x, TensorDictBase):
            self._check(x.get("observation"))
            return self._act(x)
        as_numpy = not isinstance(x, torch.Tensor)
        if as_numpy:
            try:
                x = torch.from_numpy(np.asarray(x))
            except (TypeError, ValueError) as err:
                raise ValueError(f"observation={x!r} is not allowed: the observation must be "
                                 f"numbers of shape [..., {self.obs_dim}]") from err
        self._check(x)
        dtype = x.dtype if x.is_floating_point() else torch.float32
        obs = x.to(device=self._device(), dtype=torch.float32)
        td = TensorDict({"observation": obs}, batch_size=obs.shape[:-1], device=obs.device)
        action = self._act(td).get("action").to(device=x.device, dtype=dtype)
        return action.detach().numpy() if as_numpy else action

    def _device(self) -> torch.device:
        return next(self.actor.parameters()).device

    def _check(self, obs) -> None:
        n = self.obs_dim
        if not isinstance(obs, torch.Tensor) or obs.dtype == torch.bool or obs.is_complex() or \
                not (obs.is_floating_point() or obs.dtype in INT_DTYPES):
            kind = obs.dtype if isinstance(obs, torch.Tensor) else type(obs).__name__
            raise ValueError(f"observation of dtype {kind} is not allowed: the observation must "
                             f"be real numbers of shape [..., {n}]")
        if obs.ndim == 0 or obs.shape[-1] != n:
            raise ValueError(f"observation of shape {list(obs.shape)} is not allowed: its last "
                             f"dimension must be {n} (env.observation's size: eq. 5's state, "
                             "times its history, plus the previous command if kept; "
                             "env.reset()['observation'])")
        bad = ~torch.isfinite(obs)
        if obs.is_floating_point() and bool(bad.any()):
            rows = bad.reshape(-1, n).any(-1).nonzero().flatten().tolist()
            raise ValueError(f"observation holds NaN or inf (rows {rows[:10]} of "
                             f"{bad.reshape(-1, n).shape[0]}): no action is meaningful for it "
                             "(a NaN gives a NaN action); check the sensor or the state's source")

    def _act(self, td: TensorDictBase, deterministic: bool | None = None) -> TensorDictBase:
        det = self.deterministic if deterministic is None else deterministic
        mode = ExplorationType.DETERMINISTIC if det else ExplorationType.RANDOM
        with set_exploration_type(mode):
            return self.actor(td)

    def predict(self, obs: np.ndarray | torch.Tensor, deterministic: bool = True
                ) -> np.ndarray | torch.Tensor:
        """The action of one observation ``[size]`` (-> ``[2]``) or of a batch ``[B, size]`` (->
        ``[B, 2]``), ``size`` = ``config.env.observation.size``; numpy (or a list) in, float32
        numpy out; a tensor in, a tensor out on its device. ``deterministic=False`` samples SAC's
        actions (DDPG and TD3 act deterministically either way)."""
        size = self.config.env.observation.size
        as_numpy = not isinstance(obs, torch.Tensor)
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32)) if as_numpy else obs
        if x.ndim not in (1, 2) or x.shape[-1] != size:
            raise ValueError(f"obs of shape {tuple(x.shape)} is not allowed: predict takes one "
                             f"observation [{size}] or a batch [B, {size}] (config.env.observation"
                             f".size = {size})")
        self._check(x)  # a real dtype, no NaN/inf
        device = self._device()
        with torch.inference_mode():
            td = TensorDict({"observation": x.to(device, torch.float32)},
                            batch_size=x.shape[:-1], device=device)
            action = self._act(td, deterministic).get("action")
        return action.cpu().numpy() if as_numpy else action.to(x.device)


def resolve_policy_file(path: str | os.PathLike, name: str = "best") -> Path:
    """A run dir (``checkpoints/best.pt``, falling back to ``last.pt``; ``name="last"``: only
    ``last.pt``), a checkpoints dir or a ``.pt`` file -> the checkpoint file."""
    from buv.training.checkpoint import BEST, LAST, CheckpointError, resolve_checkpoint

    p = Path(path).expanduser()
    if not p.exists():
        raise PolicyLoadError(f"checkpoint={str(path)!r}: no such run dir or checkpoint file")
    if p.is_file():
        return p
    order = {"best": (BEST, LAST), "last": (LAST,)}.get(name)
    if order is None:
        raise PolicyLoadError(f"checkpoint_name={name!r} is not allowed: one of 'best', 'last'")
    for fname in order:
        try:
            return resolve_checkpoint(p, fname)
        except CheckpointError:
            continue
    raise PolicyLoadError(f"checkpoint={str(path)!r}: no checkpoint found in this run dir "
                          f"(looked for {', '.join(order)} in {p / 'checkpoints'})")


def _run_dir_of(file: Path) -> Path:
    return file.parent.parent if file.parent.name == "checkpoints" else file.parent


def _config_of(state: dict, file: Path):
    """The run's ``TrainConfig``: the one stored in the checkpoint, else ``.hydra/config.yaml``."""
    from omegaconf import OmegaConf

    from buv.config import ConfigError, load_config

    stored = state.get("config")
    source = f"the config stored in {file}"
    if stored is None:
        cfg_file = _run_dir_of(file) / ".hydra" / "config.yaml"
        if not cfg_file.is_file():
            raise PolicyLoadError(f"checkpoint {file} holds no config (key 'config') and there is "
                                  f"no {cfg_file} beside it: cannot rebuild its actor")
        stored, source = OmegaConf.load(cfg_file), str(cfg_file)
    try:
        return load_config(stored)
    except ConfigError as err:
        raise PolicyLoadError(f"{source} does not load: {err}") from err


def load_policy(run_dir_or_pt: str | os.PathLike, deterministic: bool = True,
                device: torch.device | str = "cpu", name: str = "best") -> TrainedPolicy:
    """The trained actor of a run dir (its ``best.pt``, else ``last.pt``; ``name="last"`` for the
    final one) or of a ``.pt`` file, in eval mode, on ``device`` (see the module docstring)."""
    from buv.algorithms import get_algorithm
    from buv.training.checkpoint import CheckpointError, load_checkpoint

    file = resolve_policy_file(run_dir_or_pt, name)
    try:
        state = load_checkpoint(file, map_location=device)
    except CheckpointError as err:
        raise PolicyLoadError(str(err)) from err
    cfg = _config_of(state, file)
    actor = get_algorithm(cfg.algo.name).make_actor(cfg.model, device=device)
    try:
        actor.load_state_dict(state["actor"])
    except (KeyError, RuntimeError) as err:
        raise PolicyLoadError(f"checkpoint {file} does not fit its config "
                              f"({type(err).__name__}: {str(err).splitlines()[0][:200]})") from err
    actor.eval()
    counters = state.get("counters", {})
    info = {"checkpoint": str(file), "run_dir": str(_run_dir_of(file)), "algo": cfg.algo.name,
            "supervision": bool(cfg.supervision.enabled), "seed": cfg.seed,
            "frames": counters.get("frames"), "wall_time": counters.get("wall_time"),
            "train_eval": state.get("eval", {})}
    return TrainedPolicy(actor, cfg, deterministic, info).eval()
