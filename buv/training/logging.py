"""Where the numbers go: ``metrics.csv`` in the run dir (always; ``logger=csv`` is that file alone),
a TorchRL logger (wandb offline by default, or tensorboard) with the run's config, and the
progress: on a terminal a tqdm bar with live reward and success that log lines print above instead
of through; elsewhere (a file, a pipe, a Slurm log) a plain log line every
``PLAIN_PROGRESS_SECONDS``, since a redrawn bar there is ``\r``-joined noise between the log lines.
At the end an offline wandb run says where it is and the ``wandb sync`` command that uploads it.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import math
import os
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import torch
from tensordict import TensorDictBase
from tqdm.auto import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from buv.evaluation import outcome

PLAIN_PROGRESS_SECONDS = 30.0  # a line about this often: ~15 for the default run, one for a test

log = logging.getLogger(__name__)


def run_name(prefix: str, config: Mapping, run_dir: str | os.PathLike) -> str:
    """``<prefix>-<digest>``, the digest of the config (less the logger and resume keys) and the
    absolute run dir: the same run always gets the same name, two run dirs never share one. The
    loop saves it in the checkpoint, so a resumed run logs to the same wandb run (the name is the
    wandb id). Only [A-Za-z0-9_-], at most 63 characters, as wandb ids require."""
    keep = {k: v for k, v in config.items() if k not in ("logger", "resume")}
    blob = json.dumps(keep, sort_keys=True, default=str) + str(Path(run_dir).resolve())
    digest = hashlib.sha1(blob.encode()).hexdigest()[:8]
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in prefix)
    return f"{safe[:54]}-{digest}"


class MetricsCSV:
    """Wide CSV, one row per ``write``; a new metric name widens the header (the file is rewritten,
    which happens only the first few times). Appends across resumes, after ``truncate_after``
    dropped the rows logged after the checkpoint resumed from."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.columns: list[str] = []
        if self.path.is_file():
            with self.path.open(newline="") as f:
                self.columns = next(csv.reader(f), [])

    def write(self, row: Mapping[str, float]) -> None:
        new = [k for k in row if k not in self.columns]
        if new:
            old_rows = []
            if self.path.is_file():
                with self.path.open(newline="") as f:
                    old_rows = list(csv.DictReader(f))
            self.columns += new
            tmp = self.path.with_suffix(".csv.tmp")
            with tmp.open("w", newline="") as f:
                w = csv.DictWriter(f, self.columns)
                w.writeheader()
                w.writerows(old_rows)
            os.replace(tmp, self.path)
        line = io.StringIO()
        csv.DictWriter(line, self.columns).writerow({k: _fmt(v) for k, v in row.items()})
        with self.path.open("a", newline="") as f:  # one write per row: a kill leaves whole rows
            f.write(line.getvalue())

    def truncate_after(self, frames: int, step_key: str = "frames") -> int:
        """Keep the header and the complete rows with ``step_key <= frames`` (a resume from a
        checkpoint at ``frames`` regenerates the later ones); returns how many rows went."""
        if not self.path.is_file():
            return 0
        text = self.path.read_text()
        if text and not text.endswith("\n"):
            text = text[:text.rfind("\n") + 1]  # a row cut short by a kill
        rows = list(csv.DictReader(io.StringIO(text)))
        keep = [r for r in rows if r.get(step_key) and int(float(r[step_key])) <= frames]
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, self.columns)
            w.writeheader()
            w.writerows(keep)
        os.replace(tmp, self.path)
        return len(rows) - len(keep)


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return str(v)


class RunLogger:
    """Fans a dict of scalars out to the TorchRL logger and ``metrics.csv`` and shows the bar.
    While the bar is open, the root logger's console lines go through ``tqdm.write`` (printed
    above the bar, which is redrawn), so the two never share a line."""

    def __init__(self, backend, csv_file: MetricsCSV, bar: tqdm | None, step_key: str = "frames",
                 plain: PlainProgress | None = None):
        self.backend, self.csv, self.bar, self.step_key = backend, csv_file, bar, step_key
        self.plain = plain
        self._redirect = None
        if bar is not None:
            self._redirect = logging_redirect_tqdm([logging.getLogger()], tqdm_class=type(bar))
            self._redirect.__enter__()

    def log(self, metrics: Mapping[str, float], step: int) -> None:
        row = {self.step_key: int(step), **{k: float(v) for k, v in metrics.items()}}
        self.csv.write(row)
        if self.backend is not None:
            for k, v in row.items():
                if k != self.step_key and math.isfinite(v):
                    self.backend.log_scalar(k, v, step=int(step))

    def progress(self, frames: int, **postfix: float) -> None:
        if self.bar is not None:
            self.bar.update(frames - self.bar.n)
            self.bar.set_postfix({k: f"{v:.3g}" for k, v in postfix.items()}, refresh=False)
        elif self.plain is not None:
            self.plain.update(frames, postfix)

    def close(self) -> None:
        if self._redirect is not None:
            self._redirect.__exit__(None, None, None)
            self._redirect = None
        if self.bar is not None:
            self.bar.close()
        exp = getattr(self.backend, "experiment", None)
        if exp is not None and hasattr(exp, "finish"):  # wandb run
            where = wandb_run_dir(exp)
            exp.finish()
            if where is not None:
                log.info("wandb: offline run in %s; upload it with: wandb sync %s", where, where)
        elif exp is not None and hasattr(exp, "close"):  # TensorBoard's SummaryWriter: flushes
            exp.close()


class PlainProgress:
    """The bar's figures as a log line (``progress: 40960/180224 frames (23%), 310 frames/s, ~7 min
    left; episode_reward 12.3, success_rate 0.4``), at most every ``every`` seconds, and at the
    end."""

    def __init__(self, total: int, initial: int = 0, every: float = PLAIN_PROGRESS_SECONDS):
        self.total, self.every = int(total), float(every)
        self._start = self._last = time.monotonic()
        self._initial = int(initial)

    def update(self, frames: int, postfix: Mapping[str, float]) -> None:
        now = time.monotonic()
        if now - self._last < self.every and frames < self.total:
            return
        self._last = now
        rate = (frames - self._initial) / max(now - self._start, 1e-9)
        left = (self.total - frames) / rate if rate > 0 else float("inf")
        eta = f", ~{_duration(left)} left" if frames < self.total and math.isfinite(left) else ""
        figures = "; " + ", ".join(f"{k} {v:.3g}" for k, v in postfix.items()) if postfix else ""
        log.info("progress: %d/%d frames (%.0f%%), %.0f frames/s%s%s", frames, self.total,
                 100.0 * frames / max(self.total, 1), rate, eta, figures)


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


def wandb_run_dir(run) -> Path | None:
    """The folder of an offline wandb run (``<run dir>/wandb/offline-run-<time>-<id>``), the one
    ``wandb sync`` takes; None for an online or disabled run."""
    if getattr(getattr(run, "settings", None), "mode", None) != "offline":
        return None
    files = getattr(run, "dir", None)  # <offline-run-...>/files
    return Path(files).parent if files else None


class MetricWindow:
    """Accumulates the training figures between two log rows: the episodes that finished in each
    batch (reward, and ``buv.evaluation.outcome``'s success, reached, control steps, hold, lost:
    control steps averaged over the reached ones), the fraction of supervised actions, the
    learner's metrics and priority statistics of each update, throughput. Kept as tensors: one
    host transfer per row, none in the hot loop."""

    def __init__(self):
        self.postfix: dict[str, float] = {}
        self._reset()

    def _reset(self):
        self.episodes: list[torch.Tensor] = []  # rows of [reward, success, reached, steps, hold, lost]
        self.supervised: list[torch.Tensor] = []
        self.updates: list[TensorDictBase] = []
        self.priority: list[torch.Tensor] = []
        self.frames = 0
        self.t0 = time.perf_counter()

    def add_batch(self, batch: TensorDictBase, hold_min: float) -> None:
        nxt = batch["next"]
        done = nxt["done"].squeeze(-1)
        last = nxt.select("reached", "steps_to_reach", "steps_in_tolerance", "step_count",
                          "terminated", "episode_reward")[done]
        o = outcome(last, hold_min)  # buv.evaluation's definitions, on the finished episodes
        self.episodes.append(torch.stack((last["episode_reward"].squeeze(-1), o["success"].float(),
                                          o["reached"].float(), o["control_steps"],
                                          o["hold_fraction"], o["lost"].float()), -1))
        self.supervised.append(batch["supervised"].float().mean())
        self.frames += batch.numel()

    def add_update(self, metrics: TensorDictBase, sample: TensorDictBase) -> None:
        self.updates.append(metrics)
        td = sample["td_error"]
        w = sample.get("priority_weight", None)
        self.priority.append(torch.stack((td.max(), td.median(),
                                          w.min() if w is not None else td.new_tensor(1.0))))

    def flush(self, schedules, counters: dict, num_updates: int) -> dict[str, float]:
        dt = max(time.perf_counter() - self.t0, 1e-9)
        out: dict[str, float] = {}
        ep = torch.cat(self.episodes) if self.episodes else torch.zeros(0, 6)
        if ep.shape[0]:
            m = ep.nanmean(0).tolist()
            out.update({"train/episode_reward": m[0], "train/success_rate": m[1],
                        "train/reach_rate": m[2], "train/control_steps": m[3],
                        "train/hold_fraction": m[4], "train/lost_rate": m[5],
                        "train/episodes": float(ep.shape[0])})
        if self.supervised:
            out["train/supervised_fraction"] = torch.stack(self.supervised).mean().item()
        out.update({f"schedule/{k}": float(v) for k, v in schedules.metrics().items()})
        if self.updates:
            stacked = torch.stack(self.updates)
            for k, v in stacked.items():
                out[f"loss/{k}"] = float(v.float().nanmean()) if v.numel() else float("nan")
            pr = torch.stack(self.priority).float()
            out.update({"priority/td_error_max": float(pr[:, 0].max()),
                        "priority/td_error_median": float(pr[:, 1].mean()),
                        "priority/weight_min": float(pr[:, 2].min())})
        # wall-clock figures are named *fps / *time* (all other columns repeat exactly per seed)
        out.update({"perf/fps": self.frames / dt, "perf/updates_fps": len(self.updates) / dt,
                    "perf/updates": float(num_updates), "perf/wall_time": counters["wall_time"],
                    "perf/episodes": float(counters["episodes"])})
        self.postfix = {k.split("/")[1]: out[k] for k in
                        ("train/episode_reward", "train/success_rate", "schedule/pro_t") if k in out}
        self._reset()
        return out

    def state_dict(self) -> dict:
        """What was accumulated since the last row (for a checkpoint between two rows)."""
        def stack(xs):
            return torch.stack(xs) if xs else None

        return {"episodes": torch.cat(self.episodes) if self.episodes else None,
                "supervised": stack(self.supervised), "priority": stack(self.priority),
                "updates": torch.stack(self.updates).to_dict() if self.updates else None,
                "frames": self.frames}

    def load_state_dict(self, state: dict) -> None:
        from tensordict import TensorDict

        self._reset()
        self.episodes = [state["episodes"]] if state["episodes"] is not None else []
        self.supervised = list(state["supervised"]) if state["supervised"] is not None else []
        self.priority = list(state["priority"]) if state["priority"] is not None else []
        if state["updates"] is not None:
            n = len(self.priority)
            self.updates = list(TensorDict.from_dict(state["updates"], batch_size=[n]).unbind(0))
        self.frames = int(state["frames"])


def make_logger(cfg, run_dir: str | os.PathLike, name: str, config: Mapping | None = None,
                 total_frames: int = 0, initial_frames: int = 0) -> RunLogger:
    """``cfg``: a ``LoggerConfig``. wandb writes under ``<run_dir>/wandb`` with ``name`` as both
    its run name and id (``resume='allow'``: a resumed run appends to the same wandb run), in the
    group ``cfg.group`` (default: the sweep, see ``sweep_group``), with ``cfg.tags`` and
    ``cfg.job_type`` and the config; TensorBoard writes under ``<run_dir>/tensorboard`` with the
    config as hyper-parameters (its HParams tab) and as text."""
    from torchrl.record.loggers import get_logger

    run_dir = Path(run_dir)
    backend = None
    if cfg.backend == "wandb":
        os.environ.setdefault("WANDB_SILENT", "true")
        backend = get_logger("wandb", logger_name=str(run_dir), experiment_name=name,
                             wandb_kwargs={"offline": cfg.mode == "offline", "mode": cfg.mode,
                                           "id": name, "project": cfg.project,
                                           "entity": cfg.entity, "config": dict(config or {}),
                                           "group": cfg.group or sweep_group(),
                                           "tags": list(cfg.tags), "job_type": cfg.job_type,
                                           "log_env_packages": False})
    elif cfg.backend == "tensorboard":
        backend = get_logger("tensorboard", logger_name=str(run_dir / "tensorboard"),
                             experiment_name=name)
        if config and not initial_frames:  # once per run, not again on resume
            log_tensorboard_config(backend.experiment, config)
    bar = plain = None
    if cfg.progress_bar and sys.stderr.isatty():  # where tqdm draws
        bar = tqdm(total=total_frames, initial=initial_frames, unit="frame", dynamic_ncols=True,
                   mininterval=1.0, smoothing=0.1)
    elif cfg.progress_bar:
        plain = PlainProgress(total_frames, initial_frames)
    return RunLogger(backend, MetricsCSV(run_dir / "metrics.csv"), bar, plain=plain)


def sweep_group() -> str | None:
    """The wandb group of a job of a Hydra sweep (``-m``): its sweep dir's last two parts
    (``<date>/<time>`` for the default ``runs/multirun/<date>/<time>``); None outside a sweep."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized() or HydraConfig.get().mode != RunMode.MULTIRUN:
        return None
    return "/".join(Path(HydraConfig.get().sweep.dir).parts[-2:])


# The metrics TensorBoard's HParams tab shows beside each run's hyper-parameters.
HPARAM_METRICS = ("eval/success_rate", "train/episode_reward", "train/success_rate")


def log_tensorboard_config(writer, config: Mapping) -> None:
    """The flattened config (``algo.gamma``, ...) as the run's hyper-parameters, written into the
    run's own event file (so HParams links them to its scalars), and the whole config as text."""
    import pandas as pd
    from torch.utils.tensorboard.summary import hparams

    dotted = pd.json_normalize(dict(config), sep=".").to_dict(orient="records")[0] if config else {}
    flat = {k: v if isinstance(v, int | float | str | bool) else str(v) for k, v in dotted.items()}
    for summary in hparams(flat, {k: float("nan") for k in HPARAM_METRICS}):
        writer.file_writer.add_summary(summary)
    text = json.dumps(dict(config), indent=2, sort_keys=True, default=str)
    writer.add_text("config", "    " + text.replace("\n", "\n    "))  # a markdown code block

