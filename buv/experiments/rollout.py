"""Controllers (the PID baseline, trained checkpoints), the batched deterministic rollout, and the
per-episode metrics of ``python -m buv.eval``.

One rollout runs every episode of a scenario at once: ``len(starts) * repeats`` vehicles in one
batched env (vehicle ``i`` starts at ``starts[i % len(starts)]``), stepped without resets until all
are done or ``max_steps`` is reached; a vehicle that is done keeps stepping but its steps are
masked out (``alive``). Every controller of an evaluation sees an env built with the same seed, so
disturbance events, pushes and parameter draws are the same for all of them (common random
numbers: the event clocks draw for every vehicle every step, whatever the actions).

Metric definitions (per episode; ``docs/experiments.md``):
  success            reached the tolerance (eq. 2) at least once and never lost the target
                     (the episode was not terminated by the out-of-view timer)
  control_steps      TrackingMetrics' ``steps_to_reach``: the step at which the target first entered
                     tolerance (NaN if never) -- Tables II/III's "control steps"
  cumulative_reward  the undiscounted sum of eq. 7's reward (plus the lost penalty) over the episode
  tracking error     ``||P_o - P_c||`` [mm] with ``P_o`` the *true* target position in the body frame
                     (recomputed from the vehicle pose and the target's world position, so the state
                     disturbance's noise does not enter it), over the steps from the first reach on
                     (``step_count >= steps_to_reach``) to the episode's end; ``err_mean_mm`` is its
                     mean, ``err_p95_mm`` its 95th percentile (NaN if never reached)
  in_view_fraction   fraction of the episode's steps with the target inside the camera wedge
  lost               the episode ended because the target was out of view longer than
                     ``task.lost_time``
  hold_fraction      steps in tolerance / steps from the first reach on (as in training's eval)
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from buv.control import PIDConfig, make_pid
from buv.envs import EnvConfig, make_env
from buv.load import PolicyLoadError as CheckpointLoadError

log = logging.getLogger("buv.eval")

NEXT_KEYS = ("vehicle_pose", "vehicle_velocity", "target_world", "target_body", "fin_command",
             "fin_frequency", "reward", "in_view", "in_tolerance", "reached", "steps_to_reach",
             "steps_in_tolerance", "step_count", "episode_reward", "terminated", "truncated", "done")
FLAG_SUFFIX = "_active"  # the disturbances' event flags (state_/control_disturbance_active, push_active)

EPISODE_METRICS = ("success", "reached", "lost", "control_steps", "cumulative_reward",
                   "err_mean_mm", "err_p95_mm", "in_view_fraction", "hold_fraction", "length")


# --- controllers -----------------------------------------------------------------------------------
@dataclass
class Controller:
    """A named policy and how to attach it to an env.

    ``build(env_cfg) -> (policy, extra_transforms)``: a TensorDict module writing ``action`` and the
    transforms it needs appended to the env (the PID's state primer). ``base_env`` is the env config
    the controller was trained with (a checkpoint's) or ``None`` (use the evaluation's base).
    """

    label: str
    kind: str  # "pid" | "checkpoint"
    build: Callable[[EnvConfig], tuple[Any, list]]
    base_env: EnvConfig | None = None
    info: dict = field(default_factory=dict)


def pid_controller(pid_cfg: PIDConfig | None = None, label: str = "pid",
                   base_env: EnvConfig | None = None) -> Controller:
    """The eq. 17 PID as a complete policy: ``PIDSupervisor(..., out_key="action")`` with its
    primer appended to the env; ``control_dt`` and ``P_c`` are taken from the env it runs in."""
    pid_cfg = PIDConfig() if pid_cfg is None else pid_cfg
    pid_cfg.validate()

    def build(env_cfg: EnvConfig):
        pid = make_pid(pid_cfg, env_cfg.sim, env_cfg.task, out_key="action")
        return pid, [pid.make_primer()]

    return Controller(label, "pid", build, base_env, {"gains": pid_cfg.to_dict()})


# --- checkpoints ---------------------------------------------------------------------------------
def _is_run_dir(p: Path) -> bool:
    return (p / "checkpoints").is_dir() or any(p.glob("*.pt"))


def expand_checkpoints(paths: str | Sequence[str] | None) -> list[Path]:
    """Checkpoint arguments -> paths: a run dir, a ``.pt`` file, or a sweep dir (expanded to its
    run dirs, in job order). A path that does not exist fails here, naming it."""
    if paths is None:
        return []
    if isinstance(paths, (str, Path)):
        paths = [paths]
    out: list[Path] = []
    for raw in paths:
        p = Path(str(raw)).expanduser()
        if not p.exists():
            raise CheckpointLoadError(f"checkpoint={str(raw)!r}: no such run dir or checkpoint file")
        if p.is_dir() and not _is_run_dir(p):
            runs = sorted((d for d in p.iterdir() if d.is_dir() and _is_run_dir(d)),
                          key=lambda d: (not d.name.isdigit(), int(d.name) if d.name.isdigit() else 0, d.name))
            if not runs:
                raise CheckpointLoadError(
                    f"checkpoint={str(raw)!r}: no checkpoint found: expected {p / 'checkpoints'}"
                    " (a run dir of python -m buv.train), a .pt file, or a sweep dir of run dirs")
            out.extend(runs)
        else:
            out.append(p)
    return out


def load_checkpoint_controller(path: str | Path, name: str = "best", label: str | None = None,
                               device: str = "cpu") -> Controller:
    """A trained actor (``buv.load_policy``: a run dir's ``best.pt``, else ``last.pt``;
    ``name="last"`` for the final one; or a ``.pt`` file), acting deterministically, evaluated in
    the env config it was trained with."""
    from buv.load import load_policy

    policy = load_policy(path, deterministic=True, device=device, name=name)
    cfg = policy.config
    if label is None:
        sup = "pid" if cfg.supervision.enabled else "nosup"
        label = f"{cfg.algo.name}-{sup}-s{cfg.seed}"
        exp = _experiment_of(Path(policy.info["run_dir"]))
        if exp:
            label = f"{exp}-{label}"
        if Path(policy.info["checkpoint"]).name == "last.pt":
            label += "-last"
    return Controller(label, "checkpoint", lambda env_cfg: (policy, []), cfg.env, policy.info)


def _experiment_of(run_dir: Path) -> str | None:
    """The ``experiment=<preset>`` override of a run (for labels), if any."""
    import yaml

    f = run_dir / ".hydra" / "overrides.yaml"
    if not f.is_file():
        return None
    try:
        overrides = yaml.safe_load(f.read_text()) or []
    except yaml.YAMLError:
        return None
    for o in overrides:
        if isinstance(o, str) and o.split("=", 1)[0].lstrip("+~") == "experiment":
            return o.split("=", 1)[1]
    return None


# --- rollout ----------------------------------------------------------------------------------------
@dataclass
class Episodes:
    """The trajectories of one (controller, scenario) rollout.

    ``traj``: TensorDict [N, T]: entry t holds the state after step t+1 (the ``next`` keys of
    ``NEXT_KEYS`` and the disturbance flags), the policy's raw ``action`` at step t, and ``alive``
    (the episode was still running at that step). ``initial``: the reset state [N].
    """

    traj: TensorDictBase
    initial: TensorDictBase
    starts_mm: torch.Tensor  # [N, 2]
    start_index: torch.Tensor  # [N] index into the scenario's starts
    repeat: torch.Tensor  # [N]
    control_dt: float
    p_c: tuple[float, float]  # [m]

    @property
    def num(self) -> int:
        return self.traj.batch_size[0]

    @property
    def flags(self) -> list[str]:
        return sorted(k for k in self.traj.keys() if isinstance(k, str) and k.endswith(FLAG_SUFFIX))

    def true_target_body(self) -> torch.Tensor:
        """[N, T, 2] the target's true body-frame position [m] (no observation noise)."""
        return _to_body(self.traj["vehicle_pose"], self.traj["target_world"])


def _to_body(pose: torch.Tensor, target_world: torch.Tensor) -> torch.Tensor:
    d = target_world - pose[..., :2]
    c, s = torch.cos(pose[..., 2]), torch.sin(pose[..., 2])
    return torch.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), -1)


@torch.no_grad()
def rollout(env: EnvBase, policy, max_steps: int | None = None) -> Episodes:
    """Run ``policy`` deterministically (``ExplorationType.DETERMINISTIC``) on every vehicle of
    ``env`` for one episode each, no resets; returns the trajectories."""
    ec: EnvConfig = env.env_config
    max_steps = int(max_steps or ec.task.max_steps)
    n = env.batch_size[0]
    steps: list[TensorDictBase] = []
    alive = torch.ones(n, 1, dtype=torch.bool, device=env.device)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset()
        initial = td.select("vehicle_pose", "target_world", "target_body", strict=False).clone()
        flag_keys = None
        for _ in range(max_steps):
            td = env.step(policy(td))
            nxt = td["next"]
            if flag_keys is None:
                flag_keys = [k for k in nxt.keys() if isinstance(k, str) and k.endswith(FLAG_SUFFIX)]
            rec = nxt.select(*NEXT_KEYS, *flag_keys).clone()
            rec.set("action", td["action"].clone())
            rec.set("alive", alive.clone())
            steps.append(rec)
            alive = alive & ~nxt["done"]
            if not alive.any():
                break
            td = step_mdp(td)
    traj = torch.stack(steps, dim=1)  # [N, T]
    fixed = torch.tensor(ec.task.start.fixed_mm, dtype=torch.float32)
    idx = torch.arange(n) % fixed.shape[0]
    p_c = ec.task.workspace_center
    return Episodes(traj=traj, initial=initial, starts_mm=fixed[idx], start_index=idx,
                    repeat=torch.arange(n) // fixed.shape[0], control_dt=ec.sim.control_dt, p_c=p_c)


def run_controller(controller: Controller, env_cfg: EnvConfig, num_envs: int, seed: int,
                   device: str = "cpu") -> Episodes:
    """Build the env of ``env_cfg`` (fixed starts) with the controller's transforms and roll out."""
    policy, transforms = controller.build(env_cfg)
    env = make_env(num_envs, cfg=env_cfg, device=device, seed=seed, transforms=transforms)
    return rollout(env, policy)


# --- metrics ----------------------------------------------------------------------------------------
def _last(x: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
    """x [N, T, ...] at index last [N] along T."""
    idx = last.view(-1, *([1] * (x.ndim - 1))).expand(-1, 1, *x.shape[2:])
    return x.gather(1, idx).squeeze(1)


def episode_metrics(ep: Episodes) -> dict[str, torch.Tensor]:
    """Per-episode metrics [N] (definitions in the module docstring), plus per-flag counts of
    disturbance steps (``<flag>_steps``) and the settled-error samples (``_err_settled`` [N, T], NaN
    outside the settled steps) for pooled statistics."""
    t = ep.traj
    alive = t["alive"].squeeze(-1)  # [N, T]
    length = alive.sum(1)  # >= 1: the first step is always alive
    last = (length - 1).clamp_min(0)
    reached = _last(t["reached"].squeeze(-1), last)
    first = _last(t["steps_to_reach"].squeeze(-1), last)
    lost = _last(t["terminated"].squeeze(-1), last)
    reward = _last(t["episode_reward"].squeeze(-1), last)
    in_tol = _last(t["steps_in_tolerance"].squeeze(-1), last)
    count = t["step_count"].squeeze(-1)
    p_c = torch.tensor(ep.p_c, dtype=torch.float32)
    err = (ep.true_target_body() - p_c).norm(dim=-1) * 1000.0  # [N, T] mm
    settled = alive & reached[:, None] & (count >= first[:, None])
    err_s = torch.where(settled, err, torch.full_like(err, float("nan")))
    has = settled.any(1)
    err_mean = torch.where(has, err_s.nanmean(1), torch.full_like(reward, float("nan")))
    err_p95 = torch.where(has, torch.nanquantile(err_s, 0.95, dim=1),
                          torch.full_like(reward, float("nan")))
    in_view = (t["in_view"].squeeze(-1) & alive).sum(1).float() / length.float()
    remaining = (count.gather(1, last[:, None]).squeeze(1) - first + 1).clamp_min(1)
    hold = torch.where(reached, in_tol.float() / remaining.float(), torch.zeros_like(reward))
    out = {
        "success": reached & ~lost,
        "reached": reached,
        "lost": lost,
        "control_steps": torch.where(reached, first.float(), torch.full_like(reward, float("nan"))),
        "cumulative_reward": reward,
        "err_mean_mm": err_mean,
        "err_p95_mm": err_p95,
        "in_view_fraction": in_view,
        "hold_fraction": hold,
        "length": length,
    }
    for k in ep.flags:
        out[k.removesuffix(FLAG_SUFFIX) + "_steps"] = (t[k].squeeze(-1) & alive).sum(1)
    out["_err_settled"] = err_s
    return out


def summarize(metrics: dict[str, torch.Tensor]) -> dict[str, float]:
    """Aggregate over the episodes of one (controller, condition): rates, means over episodes,
    control steps over the reached episodes, and the tracking error pooled over all settled steps
    of all episodes (mean and 95th percentile)."""
    m = metrics
    n = int(m["success"].numel())
    steps = m["control_steps"][m["reached"]]
    pooled = m["_err_settled"].flatten()
    pooled = pooled[~torch.isnan(pooled)]

    def f(x) -> float:
        return float(x) if x is not None else float("nan")

    out = {
        "episodes": n,
        "success_rate": f(m["success"].float().mean()),
        "reach_rate": f(m["reached"].float().mean()),
        "lost_episodes": int(m["lost"].sum()),
        "control_steps": f(steps.mean()) if steps.numel() else float("nan"),
        "control_steps_max": f(steps.max()) if steps.numel() else float("nan"),
        "cumulative_reward": f(m["cumulative_reward"].mean()),
        "cumulative_reward_min": f(m["cumulative_reward"].min()),
        "err_mean_mm": f(pooled.mean()) if pooled.numel() else float("nan"),
        "err_p95_mm": f(torch.quantile(pooled, 0.95)) if pooled.numel() else float("nan"),
        "in_view_fraction": f(m["in_view_fraction"].mean()),
        "hold_fraction": f(m["hold_fraction"].mean()),
    }
    return {k: (round(v, 6) if isinstance(v, float) and math.isfinite(v) else v) for k, v in out.items()}


def episode_rows(ep: Episodes, metrics: dict[str, torch.Tensor], **fixed) -> list[dict]:
    """One dict per episode (the rows of ``episodes.csv``), ``fixed`` columns first."""
    rows = []
    keys = [k for k in metrics if not k.startswith("_")]
    for i in range(ep.num):
        row = dict(fixed)
        row.update({"episode": i, "start_x_mm": float(ep.starts_mm[i, 0]),
                    "start_y_mm": float(ep.starts_mm[i, 1]), "repeat": int(ep.repeat[i])})
        for k in keys:
            v = metrics[k][i]
            row[k] = bool(v) if v.dtype == torch.bool else (
                int(v) if not v.is_floating_point() else round(float(v), 6))
        rows.append(row)
    return rows


def per_start(ep: Episodes, metrics: dict[str, torch.Tensor]) -> list[dict]:
    """Per start position (over its repeats): Table III's columns (cumulative reward, control
    steps) and success."""
    out = []
    for s in torch.unique(ep.start_index).tolist():
        sel = ep.start_index == s
        sub = {k: v[sel] for k, v in metrics.items()}
        agg = summarize(sub)
        x, y = ep.starts_mm[sel][0].tolist()
        out.append({"start_mm": [x, y], **{k: agg[k] for k in (
            "episodes", "success_rate", "control_steps", "cumulative_reward", "err_mean_mm",
            "lost_episodes")}})
    return out


__all__ = ["CheckpointLoadError", "Controller", "EPISODE_METRICS", "Episodes", "episode_metrics",
           "episode_rows", "expand_checkpoints", "load_checkpoint_controller", "per_start",
           "pid_controller", "rollout", "run_controller", "summarize"]
