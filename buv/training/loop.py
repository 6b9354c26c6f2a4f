"""Algorithm 1 of the paper, the training loop that ``python -m buv.train`` runs (``buv.train``
validates the config and handles the run dir, resume and faults first, then calls ``train``):
builds every part top to bottom (env, the algorithm's actor and critic, behaviour policy,
learner, buffer, collector, logger), then one loop with Algorithm 1's line numbers."""

from __future__ import annotations

import logging
import signal
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
import torch

from buv import evaluation
from buv.algorithms import Learner, get_algorithm
from buv.config import TrainConfig, to_container
from buv.control import make_pid
from buv.envs.config import controller_env
from buv.policy import make_exploration_policy
from buv.replay import STEPS_KEY, make_n_step, make_replay_buffer
from buv.seeding import RunSeeds
from buv.training.checkpoint import (
    BEST,
    LAST,
    NONFINITE,
    restore_training_state,
    resume_state,
    save_training_state,
)
from buv.training.collect import WarmupPolicy, make_collector, make_train_env
from buv.training.logging import MetricsCSV, MetricWindow, make_logger, run_name
from buv.training.rundir import command, quote_path

log = logging.getLogger("buv.train")

# What a transition needs downstream (losses, priorities, the aux term): the rest of the env's
# keys stay out of the buffer, which keeps sampling and checkpoints small.
REPLAY_KEYS = ["observation", "action", "supervised", "pid_action",
               ("next", "observation"), ("next", "reward"), ("next", "done"),
               ("next", "terminated"), ("next", "truncated")]


class Interrupted(Exception):
    """SIGINT / SIGTERM stopped the run after a final checkpoint."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.exit_code = 128 + signum  # the shell's convention: 130 for SIGINT, 143 for SIGTERM


class TrainingDiverged(FloatingPointError):
    """A loss or a parameter became NaN/inf; a diagnostic checkpoint was written."""


class _StopRequest:
    """SIGINT/SIGTERM set ``signum``; the loop stops after the batch in hand, saving last.pt. A
    second signal while stopping aborts at once (the default behaviour)."""

    def __init__(self):
        self.signum: int | None = None
        self._old = {}

    def _handle(self, signum, frame):
        if self.signum is not None:
            signal.signal(signum, signal.SIG_DFL)
            _ABORTS.append(signum)
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, self._handle)
            except ValueError:  # not the main thread (a launcher's worker): leave signals alone
                pass
        return self

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


_ABORTS: list[int] = []  # the second signals of a stop (see aborted_by)


def aborted_by() -> int | None:
    """The signal that aborted this process's run (a second Ctrl-C or SIGTERM while stopping), if
    any. It raises KeyboardInterrupt wherever the run is, and what it interrupts may turn that into
    another error (torch's checkpoint writer: "unexpected pos"; tensordict's ``to_module``: a
    truth-value error), so the command asks here rather than trusting the exception's type."""
    return _ABORTS[-1] if _ABORTS else None


def train(cfg: TrainConfig, run_dir: str | Path, checkpoint: dict | None = None,
          on_start: Callable[[], None] | None = None) -> dict[str, float]:
    """Run Algorithm 1 as ``cfg`` says, writing into ``run_dir``; returns the last evaluation.
    ``checkpoint`` (``load_checkpoint``'s result) continues that run exactly. ``on_start`` is
    called once everything is built and restored, before the first write into ``run_dir``."""
    torch.set_num_threads(cfg.num_threads)
    seeds = RunSeeds(cfg.seed)
    torch.manual_seed(seeds.seed("torch"))  # network initialisation, SAC's and TD3's sampling
    np.random.seed(seeds.seed("numpy") % 2**32)  # for any library path that still reads it
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    validate = partial(evaluation.run, env_cfg=evaluation.random_starts(cfg.env),  # best.pt's set
                       num_episodes=cfg.eval.validation_starts, seed=seeds.seed("validation"),
                       hold_min=cfg.eval.hold_min, device=cfg.device)
    pid = make_pid(cfg.pid, cfg.env.sim, cfg.env.task) if cfg.needs_pid else None
    env = make_train_env(cfg.num_envs, cfg.env, pid, cfg.device, seed=cfg.seed)
    algorithm = get_algorithm(cfg.algo.name)
    actor = algorithm.make_actor(cfg.model, env.action_spec, cfg.device)
    critic = algorithm.make_critic(cfg.model, cfg.device)
    policy, schedules = make_exploration_policy(actor, cfg.exploration, cfg.supervision, pid,
                                                seed=cfg.seed)
    behaviour = WarmupPolicy(policy, cfg.init_policy,
                             generator=seeds.torch_generator("warmup", cfg.device))
    learner = Learner(cfg.algo, cfg.target_update, actor, critic, env.action_spec,
                      aux_weight=cfg.supervision.aux_weight, total_updates=cfg.total_updates)
    rb = make_replay_buffer(cfg.replay, cfg.algo.batch_size, cfg.device,
                            generator=seeds.torch_generator("replay", cfg.device))
    collector = make_collector(env, behaviour, cfg.collector.frames_per_batch, -1, cfg.device)
    n_step = make_n_step(cfg.replay.n_steps, cfg.algo.gamma)
    window = MetricWindow()
    pid_eval = None
    if cfg.eval.enabled and cfg.eval.pid_baseline:  # the PID on the same validation set
        baseline = make_pid(cfg.pid, cfg.env.sim, cfg.env.task, out_key="action")
        pid_eval = validate(baseline, transforms=[baseline.make_primer()],
                            env_cfg=evaluation.random_starts(controller_env(cfg.env)))[1]
    config = to_container(cfg)  # the run's config as saved, logged and named (once: it is slow)
    counters = {"frames": 0, "episodes": 0, "wall_time": 0.0, "best_score": None,
                "run_name": run_name(default_name(cfg), config, run_dir)}
    if checkpoint is not None:  # last: building the above drew random numbers
        counters.update(restore_training_state(checkpoint, learner=learner, schedules=schedules,
                                               rb=rb, env=env, collector=collector,
                                               window=window, warmup=behaviour))
    if checkpoint is not None and cfg.eval.enabled and counters["best_score"] is not None \
            and not (run_dir / "checkpoints" / BEST).is_file():
        log.warning("resume: %s is missing: the best score so far is forgotten and the next "
                    "evaluation writes a new best.pt", run_dir / "checkpoints" / BEST)
        counters["best_score"] = None
    if on_start is not None:
        on_start()
    if checkpoint is not None:
        dropped = MetricsCSV(run_dir / "metrics.csv").truncate_after(counters["frames"])
        log.info("resumed from %s at %d frames%s", checkpoint["path"], counters["frames"],
                 f" (dropped {dropped} metrics.csv rows logged after it)" if dropped else "")
    logger = make_logger(cfg.logger, run_dir, counters["run_name"], config,
                         cfg.total_frames, counters["frames"])
    if pid_eval is not None:
        if checkpoint is None:
            logger.log(eval_metrics(pid_eval, "pid/"), step=0)
        log.info("PID baseline (validation set): %s",
                 evaluation.summary_line(evaluation.summarize(pid_eval)))

    def save(name: str, **extra):
        return save_training_state(
            run_dir / "checkpoints" / name, actor=actor, learner=learner, schedules=schedules,
            counters=counters, algo=cfg.algo.name, config=config, **extra)

    def save_last():
        return save(LAST, eval=metrics, resume=resume_state(
            rb=rb, env=env, collector=collector, window=window, warmup=behaviour))

    frames, metrics = counters["frames"], {}
    next_eval, next_ckpt, next_log = (_next(frames, k) for k in (
        cfg.eval.interval_frames, cfg.checkpoint.interval_frames, cfg.logger.interval_frames))
    start, saved_at = time.perf_counter() - counters["wall_time"], time.monotonic()
    behaviour.active = frames < cfg.collector.init_frames
    try:
        with _StopRequest() as stop:
            for batch in (collector if frames < cfg.total_frames else ()):  # Algorithm 1, 6-15
                frames += batch.numel()
                stored = batch.select(*REPLAY_KEYS, strict=False)
                if n_step is not None:  # (s_t, a_t, n-step reward, s_{t+m}, m)
                    stored = n_step(stored).select(*REPLAY_KEYS, STEPS_KEY, strict=False)
                rb.extend(stored.reshape(-1))                                   # D <- D u {(s,a,r,s')}
                window.add_batch(batch, cfg.eval.hold_min)
                if frames > cfg.collector.init_frames and len(rb) >= cfg.algo.batch_size:
                    for _ in range(cfg.updates_per_batch):                      # lines 16-29
                        sample = rb.sample()                                    # T transitions (eq. 16)
                        out = learner.update(sample)                            # eqs. 13-15, 19
                        window.add_update(out, sample)
                        rb.update_tensordict_priority(sample)                   # e_t <- |delta_t| (PER)
                    bad = _non_finite(learner, out)  # one host sync per batch
                    if bad:
                        counters.update(frames=frames, wall_time=time.perf_counter() - start)
                        path = save(NONFINITE, sample=sample.to_dict())
                        raise TrainingDiverged(
                            f"training diverged at {frames} frames (update {learner.num_updates}): "
                            f"{', '.join(bad)} became NaN/inf; a diagnostic checkpoint with the "
                            f"last batch is in {path}. Lower algo.actor_lr / algo.critic_lr, set "
                            "algo.max_grad_norm, or check the reward scale (env.reward.*)")
                episodes = batch["next", "done"].sum()
                schedules.advance(batch.numel(), episodes, batch.numel() // cfg.num_envs)  # eqs. 18, 20
                behaviour.active = frames < cfg.collector.init_frames
                counters.update(frames=frames, episodes=counters["episodes"] + int(episodes),
                                wall_time=time.perf_counter() - start)
                done = frames >= cfg.total_frames
                if cfg.eval.enabled and (frames >= next_eval or done):         # the deterministic policy
                    val = validate(actor)[1]
                    metrics = eval_metrics(val, "eval/", baseline=pid_eval)
                    logger.log(metrics, step=frames)
                    log.info("eval @ %d frames (%.0f s): %s", frames, counters["wall_time"],
                             evaluation.summary_line(evaluation.summarize(val)))
                    score = list(evaluation.selection_score(val, cfg.eval.selection))  # on the validation set
                    if counters["best_score"] is None or score > list(counters["best_score"]):
                        counters["best_score"] = score
                        save(BEST, eval=metrics)
                    next_eval = _next(frames, cfg.eval.interval_frames)
                if frames >= next_log or done:
                    logger.log(window.flush(schedules, counters, learner.num_updates), step=frames)
                    next_log = _next(frames, cfg.logger.interval_frames)
                due = (frames >= next_ckpt or done or stop.signum is not None
                       or time.monotonic() - saved_at >= cfg.checkpoint.interval_seconds)
                if cfg.checkpoint.enabled and due:
                    save_last()
                    saved_at = time.monotonic()
                    next_ckpt = _next(frames, cfg.checkpoint.interval_frames)
                logger.progress(frames, **window.postfix)
                if stop.signum is not None:
                    name = signal.Signals(stop.signum).name
                    where = (f"saved {run_dir / 'checkpoints' / LAST}; continue with: "
                             f"{command(f'resume={quote_path(run_dir)}')}" if cfg.checkpoint.enabled else
                             "nothing saved (checkpoint.enabled=false)")
                    raise Interrupted(stop.signum, f"interrupted by {name} at {frames} frames: "
                                                   f"{where}")
                if done:
                    break
    finally:
        collector.shutdown()
        logger.close()
    log.info("done: %d frames, %d updates in %.0f s; last eval success %s", frames,
             learner.num_updates, counters["wall_time"], metrics.get("eval/success_rate", "-"))
    return metrics


# --- helpers of the loop ---------------------------------------------------------------------------
EVAL_KEYS = ("success_rate", "success_low", "success_high", "reach_rate", "hold_fraction",
             "control_steps", "control_steps_max", "lost_episodes", "cumulative_reward",
             "err_mean_mm", "episodes")


def eval_metrics(episodes: dict, prefix: str, baseline: dict | None = None) -> dict[str, float]:
    """The logged figures of one evaluation (``buv.evaluation.summarize``; control steps over the
    reached episodes), with ``beats_pid_rate`` when the PID's episodes on the same set are given."""
    s = evaluation.summarize(episodes)
    out = {prefix + k: float(s[k]) for k in EVAL_KEYS}
    if baseline is not None:
        out[prefix + "beats_pid_rate"] = float(evaluation.beats(episodes, baseline).float().mean())
    return out


def _next(frames: int, interval: int) -> int:
    return (frames // interval + 1) * interval


def _non_finite(learner: Learner, metrics) -> list[str]:
    """Names of the infinite losses (of the last update) and of the non-finite parameters: one
    stacked check, one host sync. A NaN loss is not flagged by itself (a term not run yet, e.g.
    a delayed actor's, reads NaN by design); a real one reaches the parameters in that update."""
    losses = [(k, v) for k, v in metrics.items() if str(k).startswith("loss")]
    params = list(learner.loss_module.named_parameters())
    flags = torch.stack([~torch.isinf(v).any() for _, v in losses]
                        + [torch.isfinite(p).all() for _, p in params])
    if bool(flags.all()):
        return []
    names = [k for k, _ in losses] + [f"parameter {k}" for k, _ in params]
    return [n for n, ok in zip(names, flags.tolist(), strict=True) if not ok][:6]


def default_name(cfg: TrainConfig) -> str:
    if cfg.logger.name:
        return cfg.logger.name
    sup = "pid" if cfg.supervision.enabled else "nosup"
    return f"{cfg.algo.name}-{sup}-{cfg.env.task.target.kind}-s{cfg.seed}"
