"""``python -m buv.train``: Algorithm 1 of the paper (any algorithm of ``buv.algorithms.registry``,
with or without the PID supervisor) on the batched BUV env, configured by Hydra
(``conf/config.yaml``, schema in ``buv.config``).

    python -m buv.train                                  # the paper's algorithm + PID + PER + periodic targets
    python -m buv.train algo=<name> supervision=none logger=csv total_frames=50000
    python -m buv.train experiment=method3 seed=2       # Table I's methods; experiment=paper
    python -m buv.train -m algo=<name>,<name> seed=0,1  # a sweep (joblib launcher)
    python -m buv.train resume=runs/2025-01-01/12-00-00 # continue a stopped run in its run dir

Outputs, in Hydra's run dir: ``.hydra/``, ``train.log``, ``metrics.csv``, ``checkpoints/last.pt``
and ``best.pt`` (the policy with the best evaluation so far), ``wandb/`` (offline unless
``logger.mode=online``).
"""

from __future__ import annotations

import logging
import sys
import time
from functools import partial
from pathlib import Path

import torch

from buv.algorithms import Learner, get_algorithm
from buv.config import ConfigError, TrainConfig, load_config, to_container
from buv.control import make_pid
from buv.policy import make_exploration_policy
from buv.replay import make_replay_buffer
from buv.training.checkpoint import (
    BEST,
    LAST,
    CheckpointError,
    restore_training_state,
    save_training_state,
)
from buv.training.collect import WarmupPolicy, make_collector, make_train_env
from buv.training.evaluate import evaluate_pid, evaluate_policy, summary
from buv.training.logging import MetricWindow, make_logger, run_name

log = logging.getLogger("buv.train")

# What a transition needs downstream (losses, priorities, the aux term): the rest of the env's
# keys stay out of the buffer, which keeps sampling and checkpoints small.
REPLAY_KEYS = ["observation", "action", "supervised", "pid_action",
               ("next", "observation"), ("next", "reward"), ("next", "done"),
               ("next", "terminated"), ("next", "truncated")]


def train(cfg: TrainConfig, run_dir: str | Path) -> dict[str, float]:
    """Run Algorithm 1 as ``cfg`` says, writing into ``run_dir``; returns the last evaluation."""
    torch.set_num_threads(cfg.num_threads)
    torch.manual_seed(cfg.seed)
    run_dir, eval_seed = Path(run_dir), cfg.seed + 10_000
    pid = make_pid(cfg.pid, cfg.env.sim, cfg.env.task) if cfg.needs_pid else None
    env = make_train_env(cfg.num_envs, cfg.env, pid, cfg.device, seed=cfg.seed)
    algorithm = get_algorithm(cfg.algo.name)
    actor = algorithm.make_actor(cfg.model, env.action_spec, cfg.device)
    critic = algorithm.make_critic(cfg.model, cfg.device)
    policy, schedules = make_exploration_policy(actor, cfg.exploration, cfg.supervision, pid,
                                                seed=cfg.seed)
    behaviour = WarmupPolicy(policy, cfg.init_policy)
    learner = Learner(cfg.algo, cfg.target_update, actor, critic, env.action_spec,
                      aux_weight=cfg.supervision.aux_weight)
    rb = make_replay_buffer(cfg.replay, cfg.algo.batch_size, cfg.device)
    save = partial(save_training_state, actor=actor, learner=learner, schedules=schedules, env=env,
                   algo=cfg.algo.name, config=to_container(cfg))  # config: buv.load_policy rebuilds from it
    counters = {"frames": 0, "episodes": 0, "wall_time": 0.0, "best_score": None,
                "run_name": run_name(default_name(cfg), to_container(cfg), run_dir)}
    if cfg.resume:  # the saved run name (and wandb id) wins: a resumed run logs to the same run
        counters.update(restore_training_state(cfg.resume, learner=learner, schedules=schedules,
                                               rb=rb, env=env))
        log.info("resumed from %s at %d frames", cfg.resume, counters["frames"])
    collector = make_collector(env, behaviour, cfg.collector.frames_per_batch, -1, cfg.device)
    logger = make_logger(cfg.logger, run_dir, counters["run_name"], to_container(cfg),
                         cfg.total_frames, counters["frames"])
    pid_stats = None
    if cfg.eval.enabled and cfg.eval.pid_baseline:
        pid_stats = evaluate_pid(cfg.pid, cfg.env, cfg.eval.hold_min, cfg.device, eval_seed)
        logger.log(pid_stats.metrics(prefix="pid/"), step=0)
        log.info("PID baseline: %s", summary(pid_stats))

    frames, stats, metrics, window = counters["frames"], None, {}, MetricWindow()
    next_eval, next_ckpt, next_log = (_next(frames, k) for k in (
        cfg.eval.interval_frames, cfg.checkpoint.interval_frames, cfg.logger.interval_frames))
    start = time.perf_counter() - counters["wall_time"]
    behaviour.active = frames < cfg.collector.init_frames
    for batch in (collector if frames < cfg.total_frames else ()):     # Algorithm 1, lines 6-15
        frames += batch.numel()
        rb.extend(batch.select(*REPLAY_KEYS, strict=False).reshape(-1))  # D <- D u {(s, a, r, s')}
        window.add_batch(batch, cfg.eval.hold_min)
        if frames > cfg.collector.init_frames and len(rb) >= cfg.algo.batch_size:
            for _ in range(cfg.updates_per_batch):                      # lines 16-29
                sample = rb.sample()                                    # T transitions (eq. 16)
                window.add_update(learner.update(sample), sample)       # eqs. 13-15, 19
                rb.update_tensordict_priority(sample)                   # e_t <- |delta_t| (PER)
        episodes = batch["next", "done"].sum()
        schedules.advance(batch.numel(), episodes)                      # PRO_t (eq. 18), c_t (eq. 20)
        behaviour.active = frames < cfg.collector.init_frames
        counters.update(frames=frames, episodes=counters["episodes"] + int(episodes),
                        wall_time=time.perf_counter() - start)
        done = frames >= cfg.total_frames
        if cfg.eval.enabled and (frames >= next_eval or done):         # the deterministic policy
            stats, metrics = evaluate_policy(cfg.env, actor, cfg.eval.hold_min, cfg.device,
                                             eval_seed, baseline=pid_stats)
            logger.log(metrics, step=frames)
            log.info("eval @ %d frames (%.0f s): %s", frames, counters["wall_time"], summary(stats))
            if counters["best_score"] is None or stats.score() > tuple(counters["best_score"]):
                counters["best_score"] = list(stats.score())
                save(run_dir / "checkpoints" / BEST, counters=counters, eval=metrics)
            next_eval = _next(frames, cfg.eval.interval_frames)
        if frames >= next_log or done:
            logger.log(window.flush(schedules, counters, learner.num_updates), step=frames)
            next_log = _next(frames, cfg.logger.interval_frames)
        if cfg.checkpoint.enabled and (frames >= next_ckpt or done):
            save(run_dir / "checkpoints" / LAST, counters=counters, eval=metrics, rb=rb)
            next_ckpt = _next(frames, cfg.checkpoint.interval_frames)
        logger.progress(frames, **window.postfix)
        if done:
            break
    collector.shutdown()
    logger.close()
    log.info("done: %d frames, %d updates in %.0f s; final eval %s", frames, learner.num_updates,
             counters["wall_time"], summary(stats))
    return metrics


# --- helpers of the loop ---------------------------------------------------------------------------
def _next(frames: int, interval: int) -> int:
    return (frames // interval + 1) * interval


def default_name(cfg: TrainConfig) -> str:
    if cfg.logger.name:
        return cfg.logger.name
    sup = "pid" if cfg.supervision.enabled else "nosup"
    return f"{cfg.algo.name}-{sup}-{cfg.env.task.target.kind}-s{cfg.seed}"


# --- entry point ---------------------------------------------------------------------------------
def _resume_argv(argv: list[str]) -> list[str]:
    """``resume=<run dir>``: re-apply that run's overrides (``.hydra/overrides.yaml``) before the
    new ones and write into the same run dir, so the run continues where it stopped."""
    res = [a for a in argv if a.startswith("resume=")]
    if not res or "-m" in argv or "--multirun" in argv:
        return argv
    run_dir = Path(res[-1].split("=", 1)[1]).expanduser()
    saved = run_dir / ".hydra" / "overrides.yaml"
    if not run_dir.is_dir() or not saved.is_file():
        return argv  # a .pt file, or not a run dir: the loop reports it
    import yaml

    old = [o for o in (yaml.safe_load(saved.read_text()) or []) if not o.startswith("resume=")]
    extra = [] if any(a.startswith("hydra.run.dir=") for a in argv) else [f"hydra.run.dir={run_dir}"]
    return [*old, *argv, *extra]


def _hydra_main():
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import DictConfig

    @hydra.main(version_base="1.3", config_path="../conf", config_name="config")
    def main(cfg: DictConfig) -> float:
        torch.set_num_threads(int(cfg.get("num_threads", 1)))
        try:
            config = load_config(cfg)
            result = train(config, HydraConfig.get().runtime.output_dir)
        except (ConfigError, CheckpointError) as err:
            log.error("%s", err)
            raise SystemExit(f"error: {err}") from None
        return result.get("eval/success_rate", float("nan"))

    return main


if __name__ == "__main__":
    sys.argv = [sys.argv[0], *_resume_argv(sys.argv[1:])]
    _hydra_main()()
