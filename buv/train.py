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

The loop itself is ``buv.training.loop.train`` (re-exported here). This module imports neither
torch nor the training stack until the config has been composed and validated: Hydra's tab
completion (``-sc``), a composition error and a refused value answer in about a second.
"""

from __future__ import annotations

import logging
import signal
import sys
from collections.abc import Callable
from contextlib import contextmanager
from functools import partial
from pathlib import Path

from buv.config import ConfigError, load_config, schema_defaults, to_container
from buv.lazy import lazy_names
from buv.training.rundir import (
    RunDirBusy,
    RunDirLock,
    check_fresh_run_dir,
    check_resume_config,
    collected_frames,
    command,
    quote_path,
)

log = logging.getLogger("buv.train")

# the loop and what it raises, imported on first use (they pull in torch and the training stack)
_LAZY = {name: "buv.training.loop" for name in (
    "EVAL_KEYS", "REPLAY_KEYS", "Interrupted", "TrainingDiverged", "default_name", "eval_metrics",
    "train")}


__getattr__ = lazy_names(__name__, _LAZY)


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
    from buv.training.checkpoint import LAST, load_checkpoint, run_dir_of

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
    # the config is valid: torch and the training stack from here on, torch's threads first
    import torch

    from buv.training.checkpoint import CheckpointError, load_checkpoint
    from buv.training.loop import train
    from buv.training.machine import check_machine

    torch.set_num_threads(config.num_threads)
    check_machine(config)
    with RunDirLock(run_dir):
        checkpoint, reused = None, False
        if config.resume:
            checkpoint = load_checkpoint(config.resume)
            check_resume_config(checkpoint, config, to_container(config),
                                schema_defaults(config.algo.name))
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
                     collected_frames(config.total_frames, fpb))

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


def _interrupt_behind(err: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt ``err`` was raised while handling, if any. A second Ctrl-C raises
    KeyboardInterrupt wherever the loop is, and tensordict's ``to_module`` context (TorchRL's
    target-value pass runs inside one) handles only ``Exception`` on the way out: a
    KeyboardInterrupt there leaves as "RuntimeError: Converting a tensordict to boolean value"."""
    seen: set[int] = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return err
        seen.add(id(err))
        err = err.__context__
    return None


def _interrupted(err: KeyboardInterrupt, run_dir: Path, overrides: list[str]):
    signum = getattr(err, "signum", signal.SIGINT)
    _fail(f"interrupted by {signal.Signals(signum).name} before a checkpoint could be saved: "
          f"{_state_of(run_dir, overrides)}", 128 + signum)


def _state_of(run_dir: Path, overrides: list[str]) -> str:
    """What a run that ended early left in ``run_dir``, and the command that carries on."""
    from buv.training.checkpoint import LAST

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
        hc = HydraConfig.get()
        run_dir = Path(hc.runtime.output_dir)
        overrides = [o for o in hc.overrides.task if not o.startswith("resume=")]
        # .hydra/ is ours to write once the run starts (cli() told Hydra not to): a refused
        # run, or a sweep refused by its lock, leaves every run's files as they were
        write = partial(_write_hydra_files, run_dir, cfg) if hc.output_subdir is None else None
        old_term = None
        try:
            _job_started = True  # inside the try: from here on a Ctrl-C gets the message below
            try:
                old_term = signal.signal(signal.SIGTERM, _raise_signalled)  # start-up: as Ctrl-C
            except ValueError:  # not the main thread (a launcher's worker): leave signals alone
                pass
            result = run(cfg, run_dir, on_start=write)
        except ConfigError as err:  # the config refused: before torch is imported
            _fail(f"error: {err}", 2, to_log=False)
        except KeyboardInterrupt as err:  # a second Ctrl-C, or one during start-up
            _interrupted(err, run_dir, overrides)
        except Exception as err:  # the run's own errors, from the stack run() imported
            from buv.envs.tracking import NonFiniteStateError
            from buv.training.checkpoint import CheckpointError
            from buv.training.loop import Interrupted, TrainingDiverged, aborted_by

            if (signum := aborted_by()) is not None:  # whatever error the abort turned into
                _interrupted(_Signalled(signum), run_dir, overrides)
            if (interrupt := _interrupt_behind(err)) is not None:  # a library's clean-up
                _interrupted(interrupt, run_dir, overrides)  # turned a Ctrl-C into this error
            if isinstance(err, (CheckpointError, RunDirBusy)):
                _fail(f"error: {err}", 2, to_log=False)
            if isinstance(err, (TrainingDiverged, NonFiniteStateError)):
                _fail(f"error: {err}", 1)
            if isinstance(err, Interrupted):
                _fail(str(err), err.exit_code)
            if isinstance(err, OSError):  # a full disk, a file-size limit, a dir made read-only
                _fail(f"error: writing the run failed: {err}. Once that is fixed: "
                      f"{_state_of(run_dir, overrides)}", 1)
            raise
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
    except ConfigError as err:
        _fail(f"error: {err}", 2, to_log=False)
    except Exception as err:
        from buv.training.checkpoint import CheckpointError  # what a refused resume raises

        if not isinstance(err, CheckpointError):
            raise
        _fail(f"error: {err}", 2, to_log=False)
    flags = ("-sc", "--shell-completion", "-h", "--help", "--hydra-help", "-i", "--info")
    if not any(a in flags for a in sys.argv[1:]) and not any(
            a.startswith("hydra.output_subdir=") for a in sys.argv[1:]):
        sys.argv.append("hydra.output_subdir=null")
    try:
        _hydra_main()()
    except KeyboardInterrupt:  # outside the job: Hydra composing, or exiting after a message
        _ignore_sigint()
        if not _job_started:
            print("interrupted before the run started: nothing was written; run the command "
                  "again", file=sys.stderr, flush=True)
        raise SystemExit(130) from None
    except SystemExit as exit_:
        if exit_.code in (128 + signal.SIGINT, 128 + signal.SIGTERM):
            _ignore_sigint()
        raise


def _ignore_sigint() -> None:
    """An interrupted run has saved what it could and said how to carry on: a further Ctrl-C has
    nothing left to stop, and would only break the interpreter's exit (an atexit clean-up's
    KeyboardInterrupt traceback after the resume line), so the process ignores it from here."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


_job_started = False  # set by the job: a Ctrl-C outside it then comes after its own message


if __name__ == "__main__":
    cli()
