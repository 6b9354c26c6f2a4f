"""One evaluation protocol: the start sets, the batched deterministic rollout, and the one
definition of each episode metric.

Used by the training loop's evaluation (``buv.train``: validation set, ``best.pt``), by
``python -m buv.eval`` (the paper's starts and a held-out test set), by the PID tuner
(``buv.experiments.tune_pid``) and by the training metrics of finished episodes
(``buv.training.logging.MetricWindow``). Nothing else computes success, hold or control steps.

Per-episode definitions (``docs/experiments.md`` lists the same, once). They read the episode's
last step of ``TrackingMetrics`` (``buv.transforms.metrics``) and of the env:

  reached        the target entered tolerance (eq. 2, ``task.tolerance_mm``) at least once
  control_steps  the step count at which it first did (``steps_to_reach``: an entry after the k-th
                 step counts k) -- Tables II/III's "control steps". Censored when never reached:
                 NaN here, "reached k of n" beside the mean of the reached ones in every table
  hold_fraction  the fraction of the steps from the first entry on (that step included) that were
                 in tolerance, ``steps_in_tolerance / (step_count - steps_to_reach + 1)``; 0 if
                 never reached
  lost           the episode was terminated by the out-of-view timer (``task.lost_time``)
  success        reached, held (``hold_fraction >= hold_min``, 0.95 by default) and not lost
  tracking error ``||P_o - P_c||`` [mm], ``P_o`` the *true* target position in the body frame
                 (from the vehicle pose and the target's world position: a state disturbance's
                 observation noise is not error), over the steps from the first entry on;
                 ``err_mean_mm`` its mean, ``err_p95_mm`` its 95th percentile (NaN if never reached)

Smoothness of the executed fin commands (``fin_command`` [N, T, 2]: what the fins received, after
the Gompertz shaping and any control disturbance), per episode over its own steps, ``smoothness``:

  increment      ``df_t = f_t - f_{t-1}`` per fin, for the episode's steps t = 2..L (the first
                 command, a jump from the reset's zeros, is not counted); L - 1 increments per fin
  tv_fin1/2      total variation, ``sum_t |df_t|`` of fin 1 (left) / fin 2 (right)
  tv_per_step    ``(tv_fin1 + tv_fin2) / (2 (L - 1))``: mean |increment| per fin and step
  reversals_per_step  sign reversals of the increments per fin and step: an increment reverses
                 when its sign is opposite to that of the same fin's previous non-zero increment
                 (``|df| <= REVERSAL_DEADBAND`` counts as no change, so float jitter is no move
                 and a hold between two opposite moves does not hide the reversal)
  saturated_fraction  the fraction of the episode's (step, fin) pairs with ``|f| >= SATURATION``
                 (0.99 of the bound 1); the shaping caps |f| at 0.6, so it is 0 with it on
  ``tv_per_step`` and ``reversals_per_step`` are NaN for a one-step episode (no increment).

Success requires holding because a vehicle that crosses the tolerance circle once on its way past
the target has not tracked it; ``hold_min=0`` gives "reached and never lost". The hold fraction
counts from the entry step on (not from the step after it), as ``TrackingMetrics`` keeps it, so it
is defined for every reached episode (an entry at the last step holds 1 of 1).

Start sets (every one a ``task.start`` setting of the env config; the env's seed draws the starts):
  ``fixed_starts``   the configured fixed starts (the paper's four by default), vehicle ``i`` at
                     ``fixed_mm[i % len(fixed_mm)]``
  ``random_starts``  uniform in the ``task.start`` ranges, redrawn until the target is in the
                     camera's view; the validation set (``best.pt``) and the held-out test set
                     (``buv.eval``) are two of these drawn from two different seed streams
                     (``buv.seeding.RunSeeds(seed).seed("validation")`` / ``.seed("test")``)

The rollout steps every episode of a set at once (one batched env, one vehicle per episode) with
TorchRL's ``env.rollout(break_when_all_done=True)``: no resets, a finished vehicle's records are
frozen at its last step while the others go on, so every controller run on an env built with the
same seed sees the same disturbance draws (common random numbers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from buv.envs import EnvConfig, env_config, make_env
from buv.sim.frames import world_to_body

__all__ = ["Episodes", "beats", "command_smoothness", "episode_metrics", "fixed_starts", "outcome",
           "random_starts", "rollout", "run", "selection_score", "smoothness", "summarize",
           "summary_line", "wilson_interval"]

# What the rollout keeps of each step (the ``next`` entries), besides the disturbance flags.
NEXT_KEYS = ("vehicle_pose", "vehicle_velocity", "target_world", "target_body", "fin_command",
             "fin_frequency", "reward", "in_view", "in_tolerance", "reached", "steps_to_reach",
             "steps_in_tolerance", "step_count", "episode_reward", "terminated", "truncated", "done")
FLAG_SUFFIX = "_active"  # the disturbances' event flags (state_/control_disturbance_active, push_active)
HOLD_MIN = 0.95  # default hold fraction that counts as holding
REVERSAL_DEADBAND = 1e-3  # a fin-command increment this small is no change (smoothness)
SATURATION = 0.99  # |fin command| >= this (the bound is 1) counts as saturated (smoothness)


# --- the definitions -------------------------------------------------------------------------------
def outcome(last: TensorDictBase, hold_min: float = HOLD_MIN) -> dict[str, torch.Tensor]:
    """``reached``, ``control_steps``, ``hold_fraction``, ``lost``, ``success`` [N] of episodes
    whose last step is ``last`` (TrackingMetrics' keys, ``step_count``, ``terminated``; any batch
    shape, a trailing 1 dropped). The one definition of each (module docstring)."""
    def get(key):
        return last.get(key).squeeze(-1)

    reached, first = get("reached"), get("steps_to_reach")
    since = (get("step_count") - first + 1).clamp_min(1)
    hold = torch.where(reached, get("steps_in_tolerance").float() / since.float(),
                       torch.zeros(reached.shape, device=reached.device))
    lost = get("terminated")
    return {"reached": reached,
            "control_steps": torch.where(reached, first.float(), torch.full_like(hold, math.nan)),
            "hold_fraction": hold,
            "lost": lost,
            "success": reached & (hold >= hold_min) & ~lost}


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (NaN for n = 0): unlike the normal
    approximation it stays inside [0, 1] and is not zero-width at 0 or n successes."""
    if n <= 0:
        return math.nan, math.nan
    from statistics import NormalDist

    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


# --- start sets ------------------------------------------------------------------------------------
# An evaluation reports eq. 7's reward: the training-only terms (the residual's correction cost
# ``env.residual.penalty``, the extra position weight ``env.reward.train_rho2``) are off in every
# env these two build.
_EQ7_REWARD = {"residual.penalty": 0.0, "reward.train_rho2": 0.0}


def fixed_starts(env_cfg: EnvConfig, **overrides) -> EnvConfig:
    """``env_cfg`` with its fixed starts (``task.start.fixed_mm``: the paper's four by default)."""
    return env_config(env_cfg, **{"task.start.mode": "fixed", **_EQ7_REWARD, **overrides})


def random_starts(env_cfg: EnvConfig, **overrides) -> EnvConfig:
    """``env_cfg`` with random starts inside the camera's view (``task.start`` ranges)."""
    return env_config(env_cfg, **{"task.start.mode": "random", **_EQ7_REWARD, **overrides})


# --- the rollout -----------------------------------------------------------------------------------
@dataclass
class Episodes:
    """The trajectories of one rollout (one episode per vehicle).

    ``traj``: TensorDict [N, T]: entry t holds the state after step t+1 (``NEXT_KEYS`` and the
    disturbance flags), the policy's raw ``action`` at step t, and ``alive`` (the episode was still
    running at that step); after its end an episode's entries repeat its last step.
    ``initial``: the reset state [N].
    """

    traj: TensorDictBase
    initial: TensorDictBase
    starts_mm: torch.Tensor  # [N, 2] vehicle start (x, y) [mm]
    start_index: torch.Tensor  # [N] fixed starts: index into fixed_mm; random starts: arange(N)
    repeat: torch.Tensor  # [N] fixed starts: which repeat of its start; random starts: 0
    control_dt: float  # [s]
    p_c: tuple[float, float]  # [m] workspace centre, body frame

    @property
    def num(self) -> int:
        return self.traj.batch_size[0]

    @property
    def last(self) -> TensorDictBase:
        """[N] every episode's last step."""
        return self.traj[:, -1]

    @property
    def flags(self) -> list[str]:
        return sorted(k for k in self.traj.keys() if isinstance(k, str) and k.endswith(FLAG_SUFFIX))

    def true_target_body(self) -> torch.Tensor:
        """[N, T, 2] the target's true body-frame position [m] (no observation noise)."""
        return to_body(self.traj["vehicle_pose"], self.traj["target_world"])


def to_body(pose: torch.Tensor, target_world: torch.Tensor) -> torch.Tensor:
    """The world point ``target_world`` [..., 2] in the body frame of ``pose`` [..., 3] (x, y, psi)."""
    d = target_world - pose[..., :2]
    return torch.stack(world_to_body(d[..., 0], d[..., 1], pose[..., 2]), -1)


@torch.no_grad()
def rollout(env: EnvBase, policy, max_steps: int | None = None) -> Episodes:
    """One episode per vehicle of ``env`` with ``policy`` under ``ExplorationType.DETERMINISTIC``
    (module docstring); returns the trajectories."""
    ec: EnvConfig = env.env_config
    max_steps = int(max_steps or ec.task.max_steps)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(max_steps, policy, break_when_any_done=False, break_when_all_done=True)
    nxt = td["next"]
    flags = [k for k in nxt.keys() if isinstance(k, str) and k.endswith(FLAG_SUFFIX)]
    traj = nxt.select(*NEXT_KEYS, *flags)
    traj.set("action", td["action"])
    done = nxt["done"]
    traj.set("alive", torch.cat((torch.ones_like(done[:, :1]), ~done[:, :-1]), 1))
    initial = td[:, 0].select("vehicle_pose", "target_world", "target_body")
    n = env.batch_size[0]
    if ec.task.start.mode == "fixed":
        fixed = torch.tensor(ec.task.start.fixed_mm, dtype=torch.float32)
        idx = torch.arange(n) % fixed.shape[0]
        starts, repeat = fixed[idx], torch.arange(n) // fixed.shape[0]
    else:
        idx, repeat = torch.arange(n), torch.zeros(n, dtype=torch.long)
        starts = initial["vehicle_pose"][:, :2].cpu() * 1000.0
    p_c = ec.task.workspace_center
    return Episodes(traj=traj, initial=initial, starts_mm=starts, start_index=idx, repeat=repeat,
                    control_dt=ec.sim.control_dt, p_c=p_c)


def run(policy, env_cfg: EnvConfig, num_episodes: int, seed: int, *, hold_min: float = HOLD_MIN,
        device="cpu", transforms: Sequence = (), max_steps: int | None = None
        ) -> tuple[Episodes, dict[str, torch.Tensor]]:
    """Build the env of ``env_cfg`` (``num_episodes`` vehicles, ``seed``, ``transforms`` appended:
    the PID's state primer), roll ``policy`` out once and measure every episode."""
    env = make_env(num_episodes, cfg=env_cfg, device=device, seed=seed, transforms=list(transforms))
    ep = rollout(env, policy, max_steps)
    return ep, episode_metrics(ep, hold_min)


# --- metrics ---------------------------------------------------------------------------------------
def episode_metrics(ep: Episodes, hold_min: float = HOLD_MIN) -> dict[str, torch.Tensor]:
    """Per-episode metrics [N] (``outcome`` plus ``cumulative_reward``, the tracking error,
    ``in_view_fraction``, ``length``, per-flag ``<disturbance>_steps``), and the settled-error
    samples ``_err_settled`` [N, T] (NaN outside the settled steps) for pooled statistics."""
    t, last = ep.traj, ep.last
    alive = t["alive"].squeeze(-1)  # [N, T]
    length = alive.sum(1)
    out = outcome(last, hold_min)
    reached, first = out["reached"], last["steps_to_reach"].squeeze(-1)
    count = t["step_count"].squeeze(-1)
    p_c = torch.tensor(ep.p_c, dtype=torch.float32, device=count.device)
    err = (ep.true_target_body() - p_c).norm(dim=-1) * 1000.0  # [N, T] mm
    settled = alive & reached[:, None] & (count >= first[:, None])
    nan = torch.full_like(err, math.nan)
    err_s = torch.where(settled, err, nan)
    has = settled.any(1)
    out.update({
        "cumulative_reward": last["episode_reward"].squeeze(-1),
        "err_mean_mm": torch.where(has, err_s.nanmean(1), nan[:, 0]),
        "err_p95_mm": torch.where(has, torch.nanquantile(err_s, 0.95, dim=1), nan[:, 0]),
        "in_view_fraction": (t["in_view"].squeeze(-1) & alive).sum(1).float() / length.float(),
        "length": length,
    })
    for k in ep.flags:
        out[k.removesuffix(FLAG_SUFFIX) + "_steps"] = (t[k].squeeze(-1) & alive).sum(1)
    out["_err_settled"] = err_s
    return out


def command_smoothness(command: torch.Tensor, alive: torch.Tensor) -> dict[str, torch.Tensor]:
    """The smoothness metrics [N] (module docstring) of commands ``command`` [N, T, F] over the
    steps where ``alive`` [N, T] (a prefix of each row), all episodes at once."""
    f = command.float()
    alive = alive.bool()
    valid = (alive[:, 1:] & alive[:, :-1]).unsqueeze(-1)  # [N, T-1, 1] increments inside the episode
    inc = torch.where(valid, f[:, 1:] - f[:, :-1], torch.zeros((), device=f.device))
    moves = inc.abs() > REVERSAL_DEADBAND
    sign = torch.where(moves, torch.sign(inc), torch.zeros_like(inc))
    # The sign of each fin's last non-zero increment strictly before t: index of the last move
    # up to t (cummax of its position, -1 before the first), shifted by one step.
    pos = torch.arange(inc.shape[1], device=f.device).view(1, -1, 1).expand_as(inc)
    last = torch.where(moves, pos, torch.full_like(pos, -1)).cummax(1).values
    before = torch.cat((torch.full_like(last[:, :1], -1), last[:, :-1]), 1)
    prev_sign = torch.where(before >= 0, sign.gather(1, before.clamp_min(0)), torch.zeros_like(sign))
    reversals = (sign * prev_sign < 0).sum((1, 2)).float()
    tv = inc.abs().sum(1)  # [N, F]
    n_inc = valid.squeeze(-1).sum(1).float() * f.shape[-1]  # increments of all fins
    nan = torch.full_like(n_inc, math.nan)
    saturated = (f.abs() >= SATURATION) & alive.unsqueeze(-1)
    return {
        **{f"tv_fin{k + 1}": tv[:, k] for k in range(f.shape[-1])},
        "tv_per_step": torch.where(n_inc > 0, tv.sum(1) / n_inc.clamp_min(1), nan),
        "reversals_per_step": torch.where(n_inc > 0, reversals / n_inc.clamp_min(1), nan),
        "saturated_fraction": saturated.sum((1, 2)).float()
        / (alive.sum(1).float() * f.shape[-1]).clamp_min(1),
    }


def smoothness(ep: Episodes) -> dict[str, torch.Tensor]:
    """``command_smoothness`` of the executed fin commands of every episode of ``ep``."""
    return command_smoothness(ep.traj["fin_command"], ep.traj["alive"].squeeze(-1))


def summarize(metrics: dict[str, torch.Tensor], confidence: float = 0.95) -> dict[str, float]:
    """Aggregate over the episodes of one set: the success rate with its Wilson interval
    (``success_low``, ``success_high``), counts (``successes``, ``reached`` of ``episodes``),
    control steps over the reached episodes only (censored ones are counted, not averaged),
    means over episodes, and the tracking error pooled over all settled steps of all episodes."""
    m = metrics
    n = int(m["success"].numel())
    k = int(m["success"].sum())
    steps = m["control_steps"][m["reached"]]
    pooled = m["_err_settled"].flatten()
    pooled = pooled[~torch.isnan(pooled)]
    low, high = wilson_interval(k, n, confidence)

    def f(x) -> float:
        return float(x) if x is not None else math.nan

    out = {
        "episodes": n,
        "successes": k,
        "success_rate": k / n if n else math.nan,
        "success_low": low,
        "success_high": high,
        "reached": int(m["reached"].sum()),
        "reach_rate": f(m["reached"].float().mean()),
        "lost_episodes": int(m["lost"].sum()),
        "control_steps": f(steps.mean()) if steps.numel() else math.nan,
        "control_steps_max": f(steps.max()) if steps.numel() else math.nan,
        "hold_fraction": f(m["hold_fraction"].mean()),
        "cumulative_reward": f(m["cumulative_reward"].mean()),
        "cumulative_reward_min": f(m["cumulative_reward"].min()),
        "err_mean_mm": f(pooled.mean()) if pooled.numel() else math.nan,
        "err_p95_mm": f(torch.quantile(pooled, 0.95)) if pooled.numel() else math.nan,
        "in_view_fraction": f(m["in_view_fraction"].mean()),
    }
    return {k: (round(v, 6) if isinstance(v, float) and math.isfinite(v) else v)
            for k, v in out.items()}


def selection_score(metrics: dict[str, torch.Tensor], by: str) -> tuple[float, ...]:
    """The order ``best.pt`` is kept by (larger is better; ``eval.selection``): the success rate,
    then with ``by="steps"`` fewer control steps -- an unreached episode counted at its length, the
    least it would have needed (this imputation ranks; it is never reported) -- then the mean
    cumulative reward; with ``by="reward"`` the mean cumulative reward alone."""
    success = float(metrics["success"].float().mean())
    reward = float(metrics["cumulative_reward"].mean())
    if by == "reward":
        return success, reward
    if by != "steps":
        raise ValueError(f"selection by={by!r}: 'steps' or 'reward' (eval.selection)")
    steps = torch.where(metrics["reached"], metrics["control_steps"], metrics["length"].float())
    return success, -float(steps.mean()), reward


def beats(metrics: dict[str, torch.Tensor], baseline: dict[str, torch.Tensor]) -> torch.Tensor:
    """[N] episode by episode on the same starts: reached, and in fewer control steps than the
    ``baseline`` or where the baseline never reached."""
    faster = metrics["control_steps"] < baseline["control_steps"]  # False where either is NaN
    return metrics["reached"] & (faster | ~baseline["reached"])


def summary_line(s: dict[str, float]) -> str:
    """One log line of a ``summarize`` result."""
    steps = "-" if not math.isfinite(s["control_steps"]) else f"{s['control_steps']:.1f}"
    return (f"success {s['success_rate']:.2f} [{s['success_low']:.2f}, {s['success_high']:.2f}] "
            f"({s['successes']}/{s['episodes']}), reached {s['reached']}/{s['episodes']} in "
            f"{steps} steps, hold {s['hold_fraction']:.2f}, lost {s['lost_episodes']}, "
            f"reward {s['cumulative_reward']:.1f}")
