"""``python -m buv.train``: Algorithm 1 of the paper (any algorithm of ``buv.algorithms.registry``,
with or without the PID supervisor) on the batched BUV env, configured by Hydra
(``buv/conf/config.yaml``, schema in ``buv.config``).

    python -m buv.train                                  # the paper's algorithm + PID + PER + periodic targets
    python -m buv.train algo=<name> supervision=none logger=csv total_frames=50000
    python -m buv.train experiment=method3 seed=2       # Table I's methods; experiment=paper
    python -m buv.train -m algo=<name>,<name> seed=0,1  # a sweep (joblib launcher)
    python -m buv.train resume=runs/2025-01-01/12-00-00 # continue a stopped run in its run dir

Outputs, in Hydra's run dir: ``.hydra/``, ``train.log``, ``metrics.csv``, ``checkpoints/last.pt``
and ``best.pt`` (the policy with the best evaluation so far on the validation set of
``eval.validation_starts`` seeded random starts, ``buv.evaluation``), ``wandb/`` (offline unless
``logger.mode=online``).

Faults: Ctrl-C (SIGINT) or SIGTERM (Slurm's warning before a kill) writes ``last.pt`` and exits
with 130 / 143; ``last.pt`` is also written every ``checkpoint.interval_frames`` frames and every
``checkpoint.interval_seconds``, so a SIGKILL loses at most that much. ``resume=<run dir or .pt>``
continues exactly where the checkpoint stopped (same numbers as an uninterrupted run on CPU),
dropping the rows of ``metrics.csv`` logged after it; a resume whose run dir lacks its
``.hydra/`` or ``metrics.csv`` is refused, one whose ``best.pt`` is gone writes a new one at the
next evaluation. Every other way a run ends early (a second Ctrl-C, Ctrl-C or SIGTERM during
start-up, a failed write) prints what it left and the command that carries on: ``resume=`` when
there is a ``last.pt``, else the same command into the same dir (a dir without ``last.pt`` holds
nothing to resume and is reused). A run dir is locked while a run uses it, a sweep dir while a
sweep does (``buv.training.rundir``).
"""

from __future__ import annotations

import logging
import shlex
import signal
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from functools import partial
from pathlib import Path

import numpy as np
import torch

from buv import evaluation
from buv.algorithms import Learner, get_algorithm
from buv.config import ConfigError, TrainConfig, load_config, to_container
from buv.control import make_pid
from buv.envs.tracking import NonFiniteStateError
from buv.policy import make_exploration_policy
from buv.replay import STEPS_KEY, make_n_step, make_replay_buffer
from buv.seeding import RunSeeds
from buv.training.checkpoint import (
    BEST,
    LAST,
    NONFINITE,
    CheckpointError,
    load_checkpoint,
    restore_training_state,
    resume_state,
    run_dir_of,
    save_training_state,
)
from buv.training.collect import WarmupPolicy, make_collector, make_train_env
from buv.training.logging import MetricsCSV, MetricWindow, make_logger, run_name
from buv.training.machine import check_machine
from buv.training.rundir import (
    RunDirBusy,
    RunDirLock,
    check_fresh_run_dir,
    check_resume_config,
    quote_path,
)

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
        pid_eval = validate(baseline, transforms=[baseline.make_primer()])[1]
    counters = {"frames": 0, "episodes": 0, "wall_time": 0.0, "best_score": None,
                "run_name": run_name(default_name(cfg), to_container(cfg), run_dir)}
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
    logger = make_logger(cfg.logger, run_dir, counters["run_name"], to_container(cfg),
                         cfg.total_frames, counters["frames"])
    if pid_eval is not None:
        if checkpoint is None:
            logger.log(eval_metrics(pid_eval, "pid/"), step=0)
        log.info("PID baseline (validation set): %s",
                 evaluation.summary_line(evaluation.summarize(pid_eval)))

    def save(name: str, **extra):
        return save_training_state(
            run_dir / "checkpoints" / name, actor=actor, learner=learner, schedules=schedules,
            counters=counters, algo=cfg.algo.name, config=to_container(cfg), **extra)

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
                    score = list(evaluation.selection_score(val))  # model selection: validation set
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


# --- entry point ---------------------------------------------------------------------------------
def command(*overrides: str) -> str:
    """The shell command that runs ``python -m buv.train`` with ``overrides`` (quoted for sh)."""
    return shlex.join(["python", "-m", "buv.train", *overrides])


def _override_value(arg: str) -> str:
    """The value Hydra reads from ``key=value`` (quotes removed: ``resume='/a b/run'``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        value = OverridesParser.create().parse_override(arg).value()
    except Exception:  # Hydra's grammar error: Hydra itself reports it, with its message
        return arg.split("=", 1)[1]
    return str(value)


def _resume_argv(argv: list[str]) -> list[str]:
    """``resume=<run dir or .pt in its checkpoints/>``: re-apply that run's overrides
    (``.hydra/overrides.yaml``) before the new ones and write into the same run dir, so the run
    continues where it stopped; however the path is spelled (quoted, a trailing slash, a .pt).
    A resume that cannot continue its run there raises ``ConfigError`` before Hydra starts."""
    res = [a for a in argv if a.startswith("resume=")]
    if not res:
        return argv
    value = _override_value(res[-1])
    if "-m" in argv or "--multirun" in argv:
        raise ConfigError(f"resume={value!r} is not allowed with -m/--multirun: a sweep's jobs "
                          "would all continue one run; resume each run on its own")
    if not value or value in ("null", "None"):
        return argv
    target = Path(value).expanduser()
    if not target.exists():
        raise ConfigError(f"resume={value!r}: no such run dir or checkpoint file")
    run_dir = run_dir_of(target)
    if _override_value(f"hydra.run.dir={quote_path(run_dir)}") != str(run_dir):
        raise ConfigError(f"resume={value!r} is not allowed: the run dir {str(run_dir)!r} holds "
                          "both kinds of quote, a backslash or '${', which Hydra's override "
                          "grammar cannot pass back as hydra.run.dir; rename the dir")
    saved = run_dir / ".hydra" / "overrides.yaml"
    last = run_dir / "checkpoints" / LAST
    if not saved.is_file():
        has_run = last.is_file() or (run_dir / "metrics.csv").is_file()
        if target.is_file() or last.is_file():
            load_checkpoint(target)  # an empty or corrupt checkpoint: the more basic problem
        raise ConfigError(
            f"resume={value!r} is not allowed: {saved} is missing, so the run's overrides cannot "
            "be re-applied and the run would continue under other settings"
            + (f" (its checkpoint {last} exists: restore {run_dir / '.hydra'} from a backup, "
               "or start a new run)" if has_run else
               f" ({run_dir} is not a buv run dir: expected .hydra/, metrics.csv, "
               "checkpoints/last.pt)"))
    import yaml

    old = [o for o in (yaml.safe_load(saved.read_text()) or []) if not o.startswith("resume=")]
    if target.is_dir() and not last.is_file():
        raise ConfigError(
            f"resume={value!r}: {run_dir} holds no checkpoint (checkpoints/{LAST}): the run "
            "stopped before its first one, so there is nothing to resume. Start it over in the "
            f"same dir with: {command(*old, f'hydra.run.dir={quote_path(run_dir)}')}")
    given = [_override_value(a) for a in argv if a.startswith("hydra.run.dir=")]
    if given and Path(given[-1]).expanduser().resolve() != run_dir:
        raise ConfigError(f"hydra.run.dir={given[-1]!r} is not allowed with resume={value!r}: a "
                          f"resumed run continues in its own dir, {run_dir}; to branch it, copy "
                          "that dir and resume the copy")
    return [*old, *argv, *([] if given else [f"hydra.run.dir={quote_path(run_dir)}"])]


def _write_hydra_files(run_dir: Path, cfg) -> None:
    """What Hydra writes into ``<run>/.hydra`` (config, hydra, overrides), written only once the
    run is known to start (a refused resume leaves the run's files as they were)."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    hc = HydraConfig.get()
    out = run_dir / ".hydra"
    out.mkdir(parents=True, exist_ok=True)
    for name, node in (("config.yaml", cfg), ("hydra.yaml", OmegaConf.create({"hydra": hc})),
                       ("overrides.yaml", hc.overrides.task)):
        (out / name).write_text(OmegaConf.to_yaml(node), encoding="utf-8")


def _fail(message: str, code: int, to_log: bool = True):
    """Print ``message`` once (stderr) and exit with ``code``; ``to_log``: keep it in train.log
    too (not for a run refused before it started: its run dir stays as it was)."""
    if to_log:
        record = log.makeRecord(log.name, logging.ERROR, __file__, 0, message, None, None)
        for h in logging.getLogger().handlers:
            if isinstance(h, logging.FileHandler):
                h.handle(record)
    print(message, file=sys.stderr, flush=True)
    raise SystemExit(code)


@contextmanager
def _signals_held():
    """Ctrl-C / SIGTERM wait until the block ends, then take effect: OmegaConf turns a
    KeyboardInterrupt raised inside ``OmegaConf.structured`` into an unrelated AttributeError (a
    traceback instead of the start-up interrupt message), so composing the schema is not
    interrupted mid-way. The signal is recorded and raised again right after, to the handler that
    was there before."""
    got: list[int] = []
    try:
        old = {s: signal.signal(s, lambda signum, frame: got.append(signum))
               for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread (a launcher's worker): leave signals alone
        yield
        return
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        if got:
            signal.raise_signal(got[0])


def run(cfg, run_dir: Path, on_start: Callable[[], None] | None = None) -> dict[str, float]:
    """Validate, lock the run dir, check a resume against its checkpoint (and the run dir
    against what it needs), then train; ``on_start`` runs when the run is known to start."""
    with _signals_held():
        config = load_config(cfg)
    check_machine(config)
    with RunDirLock(run_dir):
        checkpoint, reused = None, False
        if config.resume:
            checkpoint = load_checkpoint(config.resume)
            check_resume_config(checkpoint, config, to_container(config))
            done = checkpoint["counters"].get("frames", 0)
            if done and not (run_dir / "metrics.csv").is_file():
                raise CheckpointError(
                    f"resume={config.resume!r} is not allowed: {run_dir / 'metrics.csv'} is "
                    f"missing, so the rows the run logged up to {done} frames are gone and the "
                    "resumed run's metrics.csv would hold only the later ones. Restore it, or, "
                    f"to continue without them, create an empty one (touch "
                    f"{quote_path(run_dir / 'metrics.csv')}) and resume again")
            if done >= config.total_frames:
                log.info("resume=%s: the run already collected its total_frames=%d; nothing to "
                         "do (pass a larger total_frames to extend it)", config.resume,
                         config.total_frames)
        else:
            reused = check_fresh_run_dir(run_dir)
        fpb = config.collector.frames_per_batch
        if config.total_frames % fpb:
            log.info("total_frames=%d is not a multiple of collector.frames_per_batch=%d: the "
                     "run collects %d frames (whole batches)", config.total_frames, fpb,
                     -(-config.total_frames // fpb) * fpb)

        def start():
            if reused:  # an earlier run stopped before its first checkpoint: nothing to continue
                (run_dir / "metrics.csv").unlink()
                log.info("%s held a run that stopped before its first checkpoint: starting over "
                         "(its metrics.csv replaced)", run_dir)
            if on_start is not None:
                on_start()

        return train(config, run_dir, checkpoint, on_start=start)


class _Signalled(KeyboardInterrupt):
    """SIGTERM outside the training loop (start-up), raised like Ctrl-C's KeyboardInterrupt."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_signalled(signum, frame):
    raise _Signalled(signum)


def _state_of(run_dir: Path, overrides: list[str]) -> str:
    """What a run that ended early left in ``run_dir``, and the command that carries on."""
    if (run_dir / "checkpoints" / LAST).is_file():
        return (f"its last checkpoint, {run_dir / 'checkpoints' / LAST}, is intact; continue with: "
                f"{command(f'resume={quote_path(run_dir)}')}")
    again = command(*overrides, f"hydra.run.dir={quote_path(run_dir)}")
    if (run_dir / "metrics.csv").exists() or (run_dir / ".hydra").exists():
        return f"no checkpoint was written yet, nothing to resume; start it over with: {again}"
    return f"nothing of the run was written; start it with: {again}"


def _hydra_main():
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import DictConfig

    @hydra.main(version_base="1.3", config_path="pkg://buv.conf", config_name="config")
    def main(cfg: DictConfig) -> float:
        global _job_started
        _job_started = True
        n = cfg.get("num_threads", 1)
        if isinstance(n, int) and n >= 1:  # else load_config refuses it, naming the key
            torch.set_num_threads(n)
        hc = HydraConfig.get()
        run_dir = Path(hc.runtime.output_dir)
        overrides = [o for o in hc.overrides.task if not o.startswith("resume=")]
        # .hydra/ is ours to write once the run starts (cli() told Hydra not to): a refused
        # run, or a sweep refused by its lock, leaves every run's files as they were
        write = partial(_write_hydra_files, run_dir, cfg) if hc.output_subdir is None else None
        try:
            old_term = signal.signal(signal.SIGTERM, _raise_signalled)  # start-up: like Ctrl-C
        except ValueError:  # not the main thread (a launcher's worker): leave signals alone
            old_term = None
        try:
            result = run(cfg, run_dir, on_start=write)
        except (ConfigError, CheckpointError, RunDirBusy) as err:
            _fail(f"error: {err}", 2, to_log=False)
        except (TrainingDiverged, NonFiniteStateError) as err:
            _fail(f"error: {err}", 1)
        except Interrupted as stop:
            _fail(str(stop), stop.exit_code)
        except KeyboardInterrupt as err:  # a second Ctrl-C, or one during start-up
            signum = getattr(err, "signum", signal.SIGINT)
            _fail(f"interrupted by {signal.Signals(signum).name} before a checkpoint could be "
                  f"saved: {_state_of(run_dir, overrides)}", 128 + signum)
        except OSError as err:  # a full disk, a file-size limit, a dir made read-only
            _fail(f"error: writing the run failed: {err}. Once that is fixed: "
                  f"{_state_of(run_dir, overrides)}", 1)
        finally:
            if old_term is not None:
                signal.signal(signal.SIGTERM, old_term)
        return result.get("eval/success_rate", float("nan"))

    return main


def cli() -> None:
    """The command line (``python -m buv.train``; point a console script here): a resume
    re-applies its run's overrides, and ``.hydra/`` is written by ``run`` once the run is known
    to start, not by Hydra up front (``hydra.output_subdir=null``)."""
    try:
        sys.argv = [sys.argv[0], *_resume_argv(sys.argv[1:])]
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None
    flags = ("-sc", "--shell-completion", "-h", "--help", "--hydra-help", "-i", "--info")
    if not any(a in flags for a in sys.argv[1:]) and not any(
            a.startswith("hydra.output_subdir=") for a in sys.argv[1:]):
        sys.argv.append("hydra.output_subdir=null")
    try:
        _hydra_main()()
    except KeyboardInterrupt:  # outside the job: Hydra composing, or exiting after a message
        if not _job_started:
            print("interrupted before the run started: nothing was written; run the command "
                  "again", file=sys.stderr, flush=True)
        raise SystemExit(130) from None


_job_started = False  # set by the job: a Ctrl-C outside it then comes after its own message


if __name__ == "__main__":
    cli()
