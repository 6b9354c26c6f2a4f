"""The evaluation run of ``python -m buv.eval``: each controller on each condition's fixed and
held-out start sets, and what it writes (metrics.json, episodes.csv, summary.md, the plots)."""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict
from pathlib import Path

import torch

from buv import evaluation
from buv.experiments.controllers import (
    Controller,
    load_checkpoint_controller,
    pid_controller,
)
from buv.experiments.eval_config import EvalError, EvalRunConfig
from buv.experiments.outputs import episode_rows, json_safe, per_start, write_csv
from buv.experiments.scenarios import condition_name, flatten_overrides
from buv.seeding import RunSeeds

log = logging.getLogger("buv.eval")

SETS = {"starts": "the scenario's fixed starts", "test": "held-out random starts"}
TABLE_COLUMNS = (("cumulative_reward", "cum. reward", "{:.2f}"), ("err_mean_mm", "err mean [mm]", "{:.1f}"),
                 ("err_p95_mm", "err p95 [mm]", "{:.1f}"), ("in_view_fraction", "in view", "{:.2f}"),
                 ("lost_episodes", "lost", "{:d}"))


def build_controllers(cfg: EvalRunConfig) -> list[Controller]:
    """The controllers to compare: the checkpoints' actors (in the order given), then the PID."""
    mode = cfg.controller
    if mode == "auto":
        mode = "both" if cfg.checkpoint else "pid"
    ckpts = []
    if cfg.checkpoint:
        ckpts = [load_checkpoint_controller(p, cfg.checkpoint_name, device=cfg.device)
                 for p in cfg.checkpoint_paths()]
        seen: dict[str, int] = {}
        for c in ckpts:  # unique labels
            k = seen.get(c.label, 0)
            seen[c.label] = k + 1
            if k:
                c.label = f"{c.label}#{k}"
    out: list[Controller] = []
    if mode in ("checkpoint", "both"):
        out.extend(ckpts)
    if mode in ("pid", "both"):
        base = ckpts[0].base_env if ckpts else None
        out.append(pid_controller(cfg.pid, base_env=base))
    return out


def _cell(v, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def markdown_table(conditions: dict) -> str:
    """One row per condition, controller and start set: success with its 95% Wilson interval,
    "reached k of n" beside the control steps of the reached episodes (the others are censored),
    then the other aggregates."""
    head = ("| condition | controller | starts | success [95% CI] | reached | control steps "
            "(reached) | " + " | ".join(c[1] for c in TABLE_COLUMNS) + " |")
    lines = [head, "|" + "---|" * (len(TABLE_COLUMNS) + 6)]
    for cond, data in conditions.items():
        for set_name in SETS:
            for label, res in data.get(set_name, {}).items():
                success = (f"{res['success_rate']:.2f} [{_cell(res['success_low'], '{:.2f}')}, "
                           f"{_cell(res['success_high'], '{:.2f}')}]")
                cells = [_cell(res.get(key), fmt) for key, _, fmt in TABLE_COLUMNS]
                lines.append(f"| {cond} | {label} | {set_name} | {success} | {res['reached']} of "
                             f"{res['episodes']} | {_cell(res['control_steps'], '{:.1f}')} | "
                             + " | ".join(cells) + " |")
    return "\n".join(lines)


def evaluate(cfg: EvalRunConfig, out_dir: str | Path) -> dict:
    """Run every (scenario, shaping) condition for every controller; write the outputs into
    ``out_dir``; return what ``metrics.json`` holds."""
    torch.set_num_threads(cfg.num_threads)
    cfg.validate()
    t0 = time.perf_counter()
    scenarios = cfg.scenario_list()
    controllers = build_controllers(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    extra = flatten_overrides(dict(cfg.env or {}))
    seeds = RunSeeds(cfg.seed)
    rows: list[dict] = []
    conditions: dict[str, dict] = {}
    plots: list[str] = []
    videos: list[str] = []
    for sc in scenarios:
        for g in cfg.gompertz_modes():
            cond = condition_name(sc, g)
            repeats = cfg.episodes or sc.repeats
            runs, results, tests, starts = {}, {}, {}, {}
            env_cfg0 = None
            for ctl in controllers:
                try:
                    env_cfg = sc.env_config(ctl.base_env, gompertz=g, max_steps=cfg.max_steps,
                                            extra=extra)
                except ValueError as err:
                    raise EvalError(f"scenario {sc.name}: {err}") from err
                env_cfg0 = env_cfg0 or env_cfg
                n = len(env_cfg.task.start.fixed_mm) * repeats  # vehicle i -> start i % len
                sets = {"starts": (env_cfg, n)}
                if cfg.test_starts:
                    sets["test"] = (evaluation.random_starts(env_cfg), cfg.test_starts)
                for set_name, (ec, num) in sets.items():
                    policy, transforms = ctl.build(ec)  # fresh transforms: one env each
                    ep, m = evaluation.run(policy, ec, num, seeds.seed(set_name),
                                           hold_min=cfg.hold_min, device=cfg.device,
                                           transforms=transforms)
                    rows.extend(episode_rows(ep, m, controller=ctl.label, scenario=sc.name,
                                             gompertz=g, condition=cond, set=set_name,
                                             seed=cfg.seed))
                    if set_name == "starts":
                        runs[ctl.label] = ep
                        starts[ctl.label] = per_start(ep, m)
                        results[ctl.label] = {**evaluation.summarize(m),
                                              "per_start": starts[ctl.label]}
                    else:
                        tests[ctl.label] = evaluation.summarize(m)
            conditions[cond] = {"scenario": sc.name, "gompertz": g, "description": sc.description,
                                "episodes": n, "test_episodes": cfg.test_starts,
                                "max_steps": cfg.max_steps or sc.max_steps,
                                "env_overrides": sc.env_overrides(g, cfg.max_steps) | extra,
                                "starts": results, "test": tests}
            if cfg.plots:
                from buv.experiments.plots import plot_condition

                assert env_cfg0 is not None
                files = plot_condition(runs, sc, cond, out_dir, starts, cfg.plot_episode,
                                       env_cfg0.task.tolerance_mm,
                                       tuple(env_cfg0.task.workspace_center_mm),
                                       max_steps=env_cfg0.task.max_steps)
                plots.extend(p.name for p in files)
            if cfg.video:
                from buv.experiments.video import condition_video

                videos.append(condition_video({k: ep.traj for k, ep in runs.items()}, env_cfg0,
                                              out_dir / f"video_{cond}", cfg.plot_episode).name)
            for set_name, res in (("starts", results), ("test", tests)):
                for label, r in res.items():
                    log.info("%s, %s, %s: %s", cond, label, set_name, evaluation.summary_line(r))
    summary = {
        "config": json_safe(_config_dict(cfg)),
        "controllers": {c.label: json_safe({"kind": c.kind, **c.info}) for c in controllers},
        "conditions": json_safe(conditions),
        "plots": plots,
        "videos": videos,
        "wall_time_s": round(time.perf_counter() - t0, 3),
    }
    (out_dir / "metrics.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    write_csv(out_dir / "episodes.csv", rows)
    table = markdown_table(summary["conditions"])
    (out_dir / "summary.md").write_text(
        "# buv.eval\n\nMetric definitions: buv.evaluation and docs/experiments.md. starts: the "
        "scenario's fixed starts; test: held-out random starts inside the camera's view. Success: "
        f"reached, held (>= {cfg.hold_min} of the steps from the first reach on) and never lost, "
        "with its 95% Wilson interval. Control steps: mean over the reached episodes (the others "
        "are censored: counted in 'reached', never averaged). Tracking error: over the steps from "
        "the first reach on, pooled.\n\n" + table + "\n")
    log.info("wrote %s (metrics.json, episodes.csv, summary.md, %d plots)\n%s", out_dir,
             len(plots), table)
    return summary


def _config_dict(cfg: EvalRunConfig) -> dict:
    d = asdict(cfg)
    for k in ("checkpoint", "scenarios", "gompertz", "env"):
        v = getattr(cfg, k)
        if type(v).__name__ in ("ListConfig", "DictConfig"):
            from omegaconf import OmegaConf

            d[k] = OmegaConf.to_container(v, resolve=True)
    return d
