"""``build_report``: a sweep's ``report.md`` and figures, and the numbers behind them."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from buv.report.config import ReportConfig
from buv.report.figures import plot_curves, plot_final, plot_profiles
from buv.report.runs import Run, find_runs, groups_of, unfinished_note
from buv.report.stats import (
    aggregate,
    difference,
    final_score,
    fmt_p,
    holm,
    km_median,
    logrank_p,
    performance_profile,
    probability_of_improvement,
    speedup,
    time_to_threshold,
)

EVAL_METRICS = (("eval/success_rate", "success rate", "{:.2f}"),
                ("eval/control_steps", "control steps", "{:.1f}"),
                ("eval/cumulative_reward", "cumulative reward", "{:.2f}"),
                ("eval/hold_fraction", "hold fraction", "{:.2f}"))

__all__ = ["EVAL_METRICS", "ReportConfig", "build_report"]


def _arm(sup: bool | None) -> str:
    return "pid" if sup else "none" if sup is not None else "?"


def build_report(sweep_dir: str | Path, cfg: ReportConfig | None = None) -> dict:
    """Write ``report.md`` and the figures into the sweep dir (or ``cfg.out_dir``); returns the
    numbers: ``groups`` (per group and metric: the runs' final scores, mean and IQM estimates,
    how many runs have a finite score), ``improvement`` (per pair of groups), ``threshold`` (per
    algorithm and supervision arm: the censored times to the threshold and their KM medians),
    ``speedup`` (per algorithm), ``figures``."""
    cfg = cfg or ReportConfig()
    cfg.validate()
    runs = find_runs(sweep_dir, cfg.defaults)
    out_dir = Path(cfg.out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups = groups_of(runs)
    ns, seed, k = cfg.n_resamples, cfg.seed, cfg.last_k
    result: dict = {"runs": len(runs), "groups": {}, "improvement": {}, "threshold": {},
                    "speedup": {}}

    lines = [f"# Training report: `{Path(sweep_dir)}`", "",
             f"{len(runs)} runs in {len(groups)} configurations. A run's final score is the mean "
             f"of its last {k} evaluations (the training loop's validation set). Over the seeds "
             f"of a configuration: mean and IQM (interquartile mean) with 95% stratified "
             f"bootstrap CIs (rliable, {ns} resamples, seeded; percentile intervals, which at 5 "
             "seeds are narrower than their nominal 95%: they describe the spread, the "
             "comparisons rest on the exact tests below). Control steps average the "
             "reached validation episodes; a run none of whose last evaluations reached is "
             "censored: counted in *reached*, left out of the estimate. A run stopped before its "
             "total_frames is *unfinished*: its scores are those at the frames it reached, and "
             "every table counts such runs.", "",
             f"## Final scores (mean of the last {k} evaluations of each run)", "",
             "| configuration | seeds | frames | " + " | ".join(
                 f"{n} (mean) | {n} (IQM)" for _, n, _ in EVAL_METRICS) + " |",
             "|" + "---|" * (3 + 2 * len(EVAL_METRICS))]
    scores = {g: {m: [final_score(r.evals().get(m, np.full(1, np.nan)), k) for r in rs]
                  for m, _, _ in EVAL_METRICS} for g, rs in groups.items()}
    estimates = {m: aggregate({g: scores[g][m] for g in groups}, ns, seed)
                 for m, _, _ in EVAL_METRICS}
    final_fig: dict = {}
    for label, rs in groups.items():
        frames = [float(r.evals()["frames"][-1]) for r in rs]
        row = {"seeds": [r.seed for r in rs], "frames": frames}
        cells, final_fig[label] = [], {}
        for metric, _, spec in EVAL_METRICS:
            vals = scores[label][metric]
            m, q = estimates[metric][label]["mean"], estimates[metric][label]["iqm"]
            reached = sum(math.isfinite(v) for v in vals)
            row[metric] = {"values": vals, "mean": m.__dict__, "iqm": q.__dict__,
                           "reached": reached, "runs": len(vals)}
            final_fig[label][metric] = {"mean": m, "iqm": q, "reached": reached, "runs": len(vals)}
            note = f" ({reached}/{len(vals)} runs)" if reached < len(vals) else ""
            cells += [m.fmt(spec) + note, q.fmt(spec)]
        result["groups"][label] = row
        span = f"{min(frames):.0f}" if len(set(frames)) == 1 else f"{min(frames):.0f}-{max(frames):.0f}"
        lines.append(f"| {label} | {len(rs)}{unfinished_note(rs)} | {span} | " + " | ".join(cells)
                     + " |")

    lines += _held_out_section(groups, result, ns, seed)

    # probability of improvement between every two configurations
    labels = list(groups)
    if len(labels) > 1:
        lines += ["", f"## Probability of improvement (final `{cfg.metric}`)", "",
                  "P(X > Y): the probability that a run of X scores higher than a run of Y (ties "
                  "count half), with its 95% bootstrap CI (percentile: narrower than nominal at "
                  "5 runs a side); 0.5 is no difference.", "",
                  "| X | Y | P(X > Y) |", "|---|---|---|"]
        for a, b in itertools.combinations(labels, 2):
            p = probability_of_improvement(scores[a][cfg.metric], scores[b][cfg.metric], ns, seed)
            result["improvement"][f"{a} > {b}"] = p.__dict__
            lines.append(f"| {a} | {b} | {p.fmt()} |")

    # frames to threshold, per (task, algo, supervision), censored: runs of different envs apart
    by_arm: dict[tuple[str, str, bool | None], list[Run]] = {}
    for r in runs:
        by_arm.setdefault((r.task, r.algo, r.supervised), []).append(r)
    tasks = sorted({r.task for r in runs})
    task_col = len(tasks) > 1
    lines += ["", f"## Frames to `{cfg.metric}` >= {cfg.threshold}", "",
              "The first evaluation at which the run's score reached the threshold. A run that "
              "never did is right-censored at its last evaluation (it was followed that far), not "
              "dropped: the summary is the Kaplan-Meier median over the runs, with the 95% "
              "interval of the KM curve (Greenwood, log-log) read at one half ('-': the band does "
              "not cross one half, the bound is not estimable from these runs); \"not reached\" "
              "when fewer than half the runs got there."
              + (" Runs of different envs (`task`: the env keys that differ) are not pooled."
                 if task_col else ""), "",
              ("| task " if task_col else "") + "| algorithm | supervision | reached | frames (KM "
              "median [95% CI]) | wall time [s] (KM median [95% CI]) |",
              "|---" * (5 + task_col) + "|"]
    times: dict[tuple[str, str, bool | None], tuple] = {}
    for (task, algo, sup), rs in sorted(by_arm.items(),
                                        key=lambda kv: (kv[0][0], kv[0][1], not kv[0][2])):
        hits = [time_to_threshold(r.evals()["frames"], r.evals().get(cfg.metric, np.full(1, np.nan)),
                                  cfg.threshold) for r in rs]
        walls = [time_to_threshold(r.evals()["wall_time"],
                                   r.evals().get(cfg.metric, np.full(1, np.nan)), cfg.threshold)
                 for r in rs]
        fr, obs = [h[0] for h in hits], [h[1] for h in hits]
        wt = [w[0] for w in walls]
        times[(task, algo, sup)] = (fr, obs)
        med_f, med_w = km_median(fr, obs), km_median(wt, obs)
        key = (f"{task}: " if task_col else "") + f"{algo}/{_arm(sup)}"
        result["threshold"][key] = {"frames": fr, "wall_time": wt, "reached": obs,
                                    "runs": len(rs), "median": med_f.__dict__,
                                    "wall_median": med_w.__dict__}
        sup_s = "yes" if sup else ("no" if sup is not None else "?")
        lines.append(("| " + (task or "-") + " " if task_col else "")
                     + f"| {algo} | {sup_s} | {sum(obs)}/{len(rs)}{unfinished_note(rs)} | "
                     f"{med_f.fmt('{:.0f}')} | {med_w.fmt('{:.1f}')} |")
    speed = {}
    for task, algo in sorted({(t, a) for t, a, _ in by_arm}):
        if (task, algo, True) not in times or (task, algo, False) not in times:
            continue
        ratio = speedup(times[(task, algo, False)], times[(task, algo, True)], min(ns, 2000), seed)
        speed[(task, algo)] = (ratio, logrank_p(times[(task, algo, False)],
                                                times[(task, algo, True)], seed=seed))
    if speed:
        adjusted = holm([p for _, p in speed.values()])
        lines += ["", "Speed-up from supervision: KM median frames without / with (> 1: supervision "
                  "reaches the threshold sooner), 95% bootstrap CI (percentile, runs resampled "
                  "within each arm; a resample whose median is not reached counts as infinitely "
                  "slow; at 5 runs an arm narrower than nominal); '-' when either median is not "
                  "reached. Log-rank p: the two-sided test that the two arms' censored times to "
                  "the threshold come from one distribution, exact: the log-rank statistic over "
                  "every relabelling of the pooled runs (seeded random ones past 20,000), never "
                  "below 2/252 = 0.008 at 5 runs an arm. Holm: adjusted over the family of this "
                  f"table's {sum(math.isfinite(p) for _, p in speed.values())} log-rank tests.",
                  "", ("| task " if task_col else "")
                  + "| algorithm | speed-up | log-rank p | log-rank p (Holm) |",
                  "|---" * (4 + task_col) + "|"]
        for ((task, algo), (ratio, p)), q in zip(speed.items(), adjusted, strict=True):
            result["speedup"][(f"{task}: " if task_col else "") + algo] = {
                **ratio.__dict__, "logrank_p": p, "logrank_p_holm": q}
            lines.append(("| " + (task or "-") + " " if task_col else "")
                         + f"| {algo} | {ratio.fmt('{:.2f}')} | {fmt_p(p)} | {fmt_p(q)} |")

    with_pid = {t: [r for r in runs if r.task == t and r.pid()] for t in tasks}
    with_pid = {t: rs for t, rs in with_pid.items() if rs}
    if with_pid:  # one column per env: a PID's scores on different tasks are not averaged
        lines += ["", "## PID baseline (the supervisor alone, on each run's validation set)", "",
                  "| metric | " + " | ".join(
                      (f"{t}: " if task_col else "") + f"mean over {len(rs)} runs"
                      + unfinished_note(rs) for t, rs in with_pid.items()) + " |",
                  "|---" * (1 + len(with_pid)) + "|"]
        pid_est = {t: {m: aggregate({"pid": [r.pid().get(m.replace("eval/", "pid/"), math.nan)
                                             for r in rs]}, ns, seed)["pid"]["mean"]
                       for m, _, _ in EVAL_METRICS} for t, rs in with_pid.items()}
        for metric, name, spec in EVAL_METRICS:
            lines.append(f"| {name} | "
                         + " | ".join(pid_est[t][metric].fmt(spec) for t in with_pid) + " |")

    # figures
    ext = cfg.format
    taus = np.linspace(0.0, 1.0, 21)
    profiles = performance_profile({g: scores[g][cfg.metric] for g in groups}, taus,
                                   min(ns, 2000), seed)
    figs = [p for p in (
        plot_curves(groups, "frames", "env frames", out_dir / f"learning_curves_frames.{ext}",
                    threshold=cfg.threshold, reps=min(ns, 2000), seed=seed, titles=cfg.titles),
        plot_curves(groups, "wall_time", "wall time [s]",
                    out_dir / f"learning_curves_wall_time.{ext}", threshold=cfg.threshold,
                    reps=min(ns, 2000), seed=seed, titles=cfg.titles),
        plot_final(final_fig, EVAL_METRICS[:3], out_dir / f"final_scores.{ext}", titles=cfg.titles),
        plot_profiles(profiles, taus, f"final {cfg.metric} threshold tau",
                      out_dir / f"performance_profile.{ext}", titles=cfg.titles),
    ) if p is not None]
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}]({p.name})" if ext != "pdf" else f"- [{p.stem}]({p.name})" for p in figs]
    lines += ["", "## Runs", "", "| run | configuration | seed | frames | status |",
              "|---|---|---|---|---|"]
    for r in runs:
        rel = r.path.relative_to(Path(sweep_dir)) if r.path != Path(sweep_dir) else "."
        lines.append(f"| `{rel}` | {r.group} | {r.seed} | {r.evals()['frames'][-1]:.0f} | "
                     f"{r.status} |")
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    result["figures"] = [p.name for p in figs]
    result["report"] = str(out_dir / "report.md")
    return result


HELD_OUT = (("success_rate", "success", "{:.2f}", "{:+.2f}"),
            ("cumulative_reward", "cum. reward", "{:.1f}", "{:+.1f}"),
            ("control_steps", "control steps (reached)", "{:.1f}", "{:+.1f}"))


def _held_out_section(groups: dict[str, list[Run]], result: dict, ns: int, seed: int) -> list[str]:
    """The kept policies (best.pt, chosen on the validation set) on the held-out test starts and
    the paper's four starts, beside the PID on the same starts; then every two configurations'
    difference with its bootstrap CI and permutation p-value. Empty when no run has a test."""
    tested = {g: [(r, r.held_out()) for r in rs] for g, rs in groups.items()}
    tested = {g: [(r, h) for r, h in rh if h is not None] for g, rh in tested.items()}
    tested = {g: rh for g, rh in tested.items() if rh}
    if not tested:
        return []
    lines = ["", "## Held-out test of the kept policy (best.pt)", "",
             "Each run's best.pt (chosen on the validation set) on the held-out random starts "
             "(`test`, drawn from the evaluation seed's `test` stream, never the validation "
             "set's) and on the paper's four fixed starts, beside the PID on the same starts "
             "(`buv.experiments.results`). Per configuration: the mean over seeds of each run's "
             "rate or mean, 95% bootstrap CI over seeds; *reached* pools the episodes; control "
             "steps average the reached episodes only. *>= PID*: of the paper's four starts, "
             "those where the policy's cumulative reward (eq. 7) is at least the PID's, summed "
             "over seeds.", "",
             "| configuration | seeds | test success | test reached | test control steps "
             "(reached) | test cum. reward | PID test cum. reward | paper starts: success | "
             "paper starts: >= PID reward |", "|" + "---|" * 9]
    per_run: dict[str, dict[str, list[float]]] = {}
    est = {m: aggregate({g: [h["policy"]["test"][m] for _, h in rh] for g, rh in tested.items()},
                        ns, seed) for m, *_ in HELD_OUT}
    for g, rh in tested.items():
        pol = [h["policy"] for _, h in rh]
        pid = [h["pid"] for _, h in rh]
        reached = sum(p["test"]["reached"] for p in pol)
        episodes = sum(p["test"]["episodes"] for p in pol)
        steps = [p["test"]["control_steps"] for p in pol]
        finite = [s for s in steps if s is not None and math.isfinite(s)]
        steps_s = f"{np.mean(finite):.1f}" if finite else "never reached"
        pid_reward = np.mean([p["test"]["cumulative_reward"] for p in pid])
        fixed_succ = sum(p["starts"]["successes"] for p in pol)
        fixed_n = sum(p["starts"]["episodes"] for p in pol)
        ge = sum(a["cumulative_reward"] >= b["cumulative_reward"]
                 for p, q in zip(pol, pid, strict=True)
                 for a, b in zip(p["starts"]["per_start"], q["starts"]["per_start"], strict=True))
        n_starts = sum(len(p["starts"]["per_start"]) for p in pol)
        per_run[g] = {m: [p["test"][m] for p in pol] for m, *_ in HELD_OUT}
        result.setdefault("held_out", {})[g] = {
            "seeds": [r.seed for r, _ in rh], **{m: per_run[g][m] for m, *_ in HELD_OUT},
            **{f"{m}_mean": est[m][g]["mean"].__dict__ for m, *_ in HELD_OUT},
            "reached": reached, "episodes": episodes, "control_steps": steps,
            "pid_cumulative_reward": float(pid_reward), "paper_starts_success": fixed_succ,
            "paper_starts": fixed_n, "paper_starts_reward_ge_pid": ge}
        lines.append(f"| {g} | {len(rh)}{unfinished_note([r for r, _ in rh])} | "
                     f"{est['success_rate'][g]['mean'].fmt('{:.2f}')} | "
                     f"{reached} of {episodes} | {steps_s} | "
                     f"{est['cumulative_reward'][g]['mean'].fmt('{:.1f}')} | {pid_reward:.1f} | "
                     f"{fixed_succ} of {fixed_n} | {ge} of {n_starts} |")
    labels = list(tested)
    if len(labels) > 1:
        pairs = list(itertools.combinations(labels, 2))
        diffs = {(a, b, m): difference(per_run[a][m], per_run[b][m], ns, seed)
                 for a, b in pairs for m, *_ in HELD_OUT}
        adjusted = dict(zip(diffs, holm([d.p for d in diffs.values()]), strict=True))
        family = sum(math.isfinite(d.p) for d in diffs.values())
        lines += ["", "### Differences on the held-out test", "",
                  "X - Y of the mean over seeds with its 95% permutation interval (the shifts of X "
                  "that the test below does not reject: exact coverage under a shift model at any "
                  "n) and the two-sided permutation p-value (exact over every relabelling of the "
                  "seeds when there are at most 20,000; at 5 seeds a side never below 2/252 = "
                  "0.008). Holm: the p-value adjusted over the family of this table's "
                  f"{family} tests (every pair and metric); a verdict uses the adjusted p of its "
                  "own stated family. Control steps: each seed's mean over its reached test "
                  "episodes, shown with the seeds it is over and the episodes reached on each "
                  "side (a seed that reached none is left out, censored).", "",
                  "| X | Y | " + " | ".join(f"{n}: X - Y [95% CI] | p | p (Holm)"
                                            for _, n, _, _ in HELD_OUT)
                  + " |", "|" + "---|" * (2 + 3 * len(HELD_OUT))]
        held = result["held_out"]
        for a, b in pairs:
            cells, key = [], f"{a} - {b}"
            for m, _, _, dspec in HELD_OUT:
                d, q = diffs[(a, b, m)], adjusted[(a, b, m)]
                result.setdefault("held_out_difference", {}).setdefault(key, {})[m] = {
                    **d.__dict__, "p_holm": q, "family": family}
                n = (f" (seeds {d.n_x}, {d.n_y}; reached {held[a]['reached']}/"
                     f"{held[a]['episodes']}, {held[b]['reached']}/{held[b]['episodes']})"
                     if m == "control_steps" else "")
                cells += [d.fmt(dspec) + n, d.fmt_p(), fmt_p(q)]
            lines.append(f"| {a} | {b} | " + " | ".join(cells) + " |")
    return lines
