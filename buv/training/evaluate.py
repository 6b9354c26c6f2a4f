"""Evaluation of a deterministic policy from the paper's four starts (Table II's metrics).

Each of the four vehicles of a ``task.start.mode=fixed`` env starts at one of the paper's starts
((300, +-200) and (800, +-200) mm, target at the origin) and runs one episode; the figures are
taken from the episode's last step (a vehicle that is done stops counting).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from buv.envs import EnvConfig, make_env
from buv.envs.task import PAPER_STARTS_MM
from buv.seeding import RunSeeds


@dataclass
class EpisodeStats:
    """Per start (one entry per vehicle): what Table II reports, plus whether it held."""

    reached: torch.Tensor  # bool [S]: the target entered tolerance at least once
    control_steps: torch.Tensor  # int [S]: steps until it first did (-1 if never)
    hold: torch.Tensor  # float [S]: fraction of the steps from the first reach on that were in tolerance
    reward: torch.Tensor  # float [S]: undiscounted episode return
    lost: torch.Tensor  # bool [S]: the episode ended because the target was out of view too long
    hold_min: float  # hold fraction that counts as holding

    @property
    def success(self) -> torch.Tensor:
        """Reached, held for >= hold_min of the remaining steps, and never lost."""
        return self.reached & (self.hold >= self.hold_min) & ~self.lost

    def metrics(self, prefix: str = "eval/") -> dict[str, float]:
        steps = self.control_steps.float()
        reached_steps = steps[self.reached]
        out = {
            "success_rate": self.success.float().mean(),
            "reach_rate": self.reached.float().mean(),
            "hold_fraction": self.hold.mean(),
            "hold_fraction_min": self.hold.min(),
            "control_steps": reached_steps.mean() if reached_steps.numel() else torch.tensor(float("nan")),
            "control_steps_max": reached_steps.max() if reached_steps.numel() else torch.tensor(float("nan")),
            "cumulative_reward": self.reward.mean(),
        }
        for i in range(steps.numel()):
            out[f"control_steps_{i}"] = steps[i] if self.reached[i] else torch.tensor(float("nan"))
            out[f"hold_{i}"] = self.hold[i]
        return {prefix + k: float(v) for k, v in out.items()}

    def score(self) -> tuple[float, float, float]:
        """Ordering for the best checkpoint: success rate, then fewer control steps (an unreached
        start counts as the episode length), then reward."""
        worst = float(self.control_steps.max().clamp_min(0)) if self.reached.all() else 1e9
        steps = torch.where(self.reached, self.control_steps.float(), torch.tensor(1e9))
        return (float(self.success.float().mean()), -float(steps.mean()) if worst < 1e9 else -1e9,
                float(self.reward.mean()))

    def table(self, starts_mm=PAPER_STARTS_MM) -> list[dict]:
        rows = []
        for i in range(self.reached.numel()):
            x, y = starts_mm[i % len(starts_mm)]
            rows.append({"start_mm": (x, y), "reached": bool(self.reached[i]),
                         "control_steps": int(self.control_steps[i]),
                         "hold": round(float(self.hold[i]), 4), "reward": round(float(self.reward[i]), 3),
                         "lost": bool(self.lost[i]), "success": bool(self.success[i])})
        return rows


def make_eval_env(env_cfg: EnvConfig, device="cpu", seed: int = 0, transforms=()) -> EnvBase:
    """The env of ``env_cfg`` with the paper's four fixed starts (one vehicle each)."""
    starts = env_cfg.task.start.fixed_mm
    return make_env(len(starts), cfg=env_cfg, device=device, seed=seed, transforms=list(transforms),
                    **{"task.start.mode": "fixed"})


@torch.no_grad()
def run_episodes(env: EnvBase, policy, hold_min: float = 0.95, max_steps: int | None = None
                 ) -> EpisodeStats:
    """One episode per vehicle with ``policy`` (a TensorDict module writing ``action``) under
    ``ExplorationType.DETERMINISTIC``."""
    max_steps = max_steps or env.env_config.task.max_steps
    n = env.batch_size[0]
    alive = torch.ones(n, 1, dtype=torch.bool, device=env.device)
    last: TensorDictBase | None = None
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset()
        for _ in range(max_steps):
            td = env.step(policy(td))
            nxt = td["next"]
            cur = nxt.select("reached", "steps_to_reach", "steps_in_tolerance", "step_count",
                             "episode_reward", "terminated")
            last = cur if last is None else cur.where(alive, last)  # done vehicles keep their last step
            alive = alive & ~nxt["done"]
            if not alive.any():
                break
            td = step_mdp(td)
    assert last is not None
    reached = last["reached"].squeeze(-1)
    first = last["steps_to_reach"].squeeze(-1)
    remaining = (last["step_count"].squeeze(-1) - first + 1).clamp_min(1)
    hold = torch.where(reached, last["steps_in_tolerance"].squeeze(-1).float() / remaining.float(),
                       torch.zeros_like(remaining, dtype=torch.float32))
    return EpisodeStats(reached=reached, control_steps=torch.where(reached, first, -1),
                        hold=hold, reward=last["episode_reward"].squeeze(-1),
                        lost=last["terminated"].squeeze(-1), hold_min=hold_min)


def evaluate_policy(env_cfg: EnvConfig, policy, hold_min: float = 0.95, device="cpu",
                    seed: int = 0, baseline: EpisodeStats | None = None
                    ) -> tuple[EpisodeStats, dict[str, float]]:
    """The deterministic ``policy`` from the paper's four starts, on a fresh env (every evaluation
    sees the same disturbance draws); metrics under ``eval/``, with ``eval/beats_pid_rate`` (the
    fraction of starts reached in fewer control steps than ``baseline``) when one is given."""
    stats = run_episodes(make_eval_env(env_cfg, device, seed=seed), policy, hold_min)
    metrics = stats.metrics()
    if baseline is not None:
        beats = stats.reached & baseline.reached & (stats.control_steps < baseline.control_steps)
        metrics["eval/beats_pid_rate"] = float(beats.float().mean())
    return stats, metrics


def evaluate_pid(pid_cfg, env_cfg: EnvConfig, hold_min: float = 0.95, device="cpu",
                 seed: int = 0) -> EpisodeStats:
    """The PID supervisor alone from the same starts: the baseline the policy should beat."""
    from buv.control import make_pid

    pid = make_pid(pid_cfg, env_cfg.sim, env_cfg.task, out_key="action")
    env = make_eval_env(env_cfg, device, seed=seed, transforms=[pid.make_primer()])
    return run_episodes(env, pid, hold_min)


def summary(stats: EpisodeStats | None) -> str:
    """One line: success and, per start, control steps and hold fraction."""
    if stats is None:
        return "(no evaluation)"
    per = ", ".join(f"{r['start_mm'][0]:.0f},{r['start_mm'][1]:+.0f}: "
                    f"{r['control_steps'] if r['reached'] else '-'} steps hold {r['hold']:.2f}"
                    f"{' LOST' if r['lost'] else ''}" for r in stats.table())
    return f"success {float(stats.success.float().mean()):.2f} [{per}]"


# --- python -m buv.training.evaluate <run dir> [best|last] ----------------------------------------
def evaluate_run(run_dir, which: str = "best", hold_min: float | None = None) -> dict:
    """Re-evaluate a run's kept policy (``checkpoints/<which>.pt``) and the PID supervisor of its
    config from the paper's four starts; returns ``{"policy": rows, "pid": rows}``."""
    from buv.load import load_policy

    loaded = load_policy(run_dir, name=which)
    cfg, actor = loaded.config, loaded
    hold_min = cfg.eval.hold_min if hold_min is None else hold_min
    seed = RunSeeds(cfg.seed).seed("eval")  # the stream the training loop evaluates on
    policy = run_episodes(make_eval_env(cfg.env, cfg.device, seed=seed), actor, hold_min)
    baseline = evaluate_pid(cfg.pid, cfg.env, hold_min, cfg.device, seed=seed)
    return {"frames": loaded.info["frames"], "wall_time": loaded.info["wall_time"],
            "policy": policy.table(), "pid": baseline.table()}


def main(argv=None) -> None:
    import argparse

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("which", nargs="?", default="best", choices=("best", "last"))
    args = ap.parse_args(argv)
    out = evaluate_run(args.run_dir, args.which)
    print(f"{args.which}.pt: {out['frames']} frames, {out['wall_time']:.0f} s of training")
    print(f"{'start [mm]':>14} | {'policy steps':>12} {'hold':>5} {'reward':>8} | "
          f"{'PID steps':>9} {'hold':>5} {'reward':>8}")
    for p, q in zip(out["policy"], out["pid"], strict=True):
        def cell(r):
            return f"{r['control_steps'] if r['reached'] else '-':>5} {r['hold']:>5.2f} {r['reward']:>8.2f}"
        x, y = p["start_mm"]
        print(f"{f'({x:.0f}, {y:+.0f})':>14} | {'':>6}{cell(p)} | {'':>3}{cell(q)}")


if __name__ == "__main__":
    main()
