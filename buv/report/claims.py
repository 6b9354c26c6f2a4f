"""The claims table of ``docs/results.md``, recomputed from the committed raw results alone.

    python -m buv.report.claims docs/results      # prints the table, writes docs/results/claims.md

Each row is one statement of the paper, tested on our plant: its endpoints (the paper's, in the
paper's direction) form the row's family, every endpoint's p-value is given raw and Holm-adjusted
over that family, and each endpoint's verdict uses the adjusted p: **supported** (adjusted p <=
0.05, the paper's direction), **contradicted** (adjusted p <= 0.05, the other direction) or *not
separated*. The tests (``buv.report.stats``): permutation tests over seeds, exact at 5 against 5
(never below 2/252 = 0.008, so a family of m tests cannot go below m x 0.008 after Holm), the
permutation log-rank test for the censored frames to 90% validation success, the sign-flip test
for a policy against the deterministic PID (never below 2/32 = 0.0625 at 5 seeds); intervals are
the permutation intervals of the same tests, except the speed-up's (a percentile bootstrap,
flagged). The evaluation-only studies (Table III, the Gompertz shaping) compare five policies on
shared episodes: their rows rest on the two-level paired bootstrap of ``buv.experiments.studies``
(seeds and episodes resampled, percentile) at the Bonferroni level 1 - 0.05/m of the row's family,
beside how many of the five seeds go the same way; that is a statement about these five policies'
episodes, since no test over 5 seeds can reach 0.05.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from buv.report.runs import ReportError, Run, find_runs, groups_of
from buv.report.stats import (
    ALPHA,
    clopper_pearson,
    difference,
    fisher_p,
    fmt_p,
    holm,
    km_median,
    logrank_p,
    signflip,
    speedup,
    time_to_threshold,
)

CLAIMS_FILE = "claims.md"
THRESHOLD = 0.9  # validation success for "frames to threshold" (the training reports' default)
log = logging.getLogger("buv.report")

__all__ = ["CLAIMS_FILE", "Claim", "Endpoint", "build_claims", "main"]


@dataclass
class Endpoint:
    """One test of a claim: ``want`` is the paper's direction (+1: the effect should be > 0)."""

    name: str
    effect: str  # the estimate with its interval, as printed
    value: float
    want: int
    p: float = math.nan  # raw p-value (NaN: an interval-only endpoint, see ``low``/``high``)
    low: float = math.nan  # the family-level interval (interval-only endpoints)
    high: float = math.nan
    p_holm: float = math.nan

    def verdict(self) -> str:
        if math.isfinite(self.p):
            if not (math.isfinite(self.p_holm) and self.p_holm <= ALPHA):
                return "not separated"
            sign = 1 if self.value > 0 else -1 if self.value < 0 else 0
        else:
            sign = 1 if self.low > 0 else -1 if self.high < 0 else 0
            if sign == 0:
                return "not separated"
        return "**supported**" if sign == self.want else "**contradicted**"


@dataclass
class Claim:
    key: str
    paper: str
    setting: str
    n: str
    endpoints: list[Endpoint]
    note: str = ""
    interval_family: bool = False  # interval-only (Bonferroni) instead of Holm-adjusted p

    def adjust(self) -> Claim:
        for e, q in zip(self.endpoints, holm([e.p for e in self.endpoints]), strict=True):
            e.p_holm = q
        return self

    def row(self) -> str:
        m = len(self.endpoints)
        effects = "; ".join(f"{e.name}: {e.effect}" for e in self.endpoints)
        if self.interval_family:
            raw = "-"
            adjusted = f"none: {m} intervals at {100 * (1 - ALPHA / m):.1f}% (Bonferroni, m = {m})"
        else:
            raw = "; ".join(f"{e.name} {fmt_p(e.p)}" for e in self.endpoints)
            adjusted = "; ".join(f"{e.name} {fmt_p(e.p_holm)}" for e in self.endpoints) + f" (m = {m})"
        verdict = "; ".join(f"{e.name}: {e.verdict()}" for e in self.endpoints)
        if self.note:
            verdict += f". {self.note}"
        return (f"| {self.key} | {self.paper} | {self.setting} | {self.n} | {effects} | {raw} | "
                f"{adjusted} | {verdict} |")


HEADER = ["| # | the paper's claim | our setting (where it differs from the paper's) | n | "
          "effect [95% CI] | p (raw) | p (Holm, over the row's m tests) | verdict |",
          "|---|---|---|---|---|---|---|---|"]


# --- training experiments --------------------------------------------------------------------------
def _test(r: Run, metric: str) -> float:
    """The run's held-out test ``metric``; NaN where it has none (control steps of a policy that
    reached no held-out start: censored, left out of the difference and counted beside it)."""
    v = r.held_out()["policy"]["test"][metric]
    return math.nan if v is None else float(v)


def _reached(rs: Sequence[Run]) -> str:
    tests = [r.held_out()["policy"]["test"] for r in rs]
    return f"{sum(t['reached'] for t in tests)}/{sum(t['episodes'] for t in tests)}"


def _times(rs: Sequence[Run]) -> tuple[list[float], list[bool]]:
    hits = [time_to_threshold(r.evals()["frames"], r.evals()["eval/success_rate"], THRESHOLD)
            for r in rs]
    return [h[0] for h in hits], [h[1] for h in hits]


def _diff(name: str, x: Sequence[Run], y: Sequence[Run], metric: str, want: int, spec: str,
          seed: int) -> Endpoint:
    d = difference([_test(r, metric) for r in x], [_test(r, metric) for r in y], seed=seed)
    effect = d.fmt(spec)
    if metric == "control_steps":  # shown with the success it was counted on
        sx = np.mean([_test(r, "success_rate") for r in x])
        sy = np.mean([_test(r, "success_rate") for r in y])
        effect += (f" (over reached episodes {_reached(x)} and {_reached(y)}; success {sx:.2f} "
                   f"and {sy:.2f})")
    return Endpoint(name, effect, d.value, want, d.p)


def _faster(x: Sequence[Run], y: Sequence[Run], seed: int) -> Endpoint:
    """Frames to 90% validation success, ``x`` against ``y``: the log-rank p, the KM medians and
    their ratio y/x (> 1: x faster) with its percentile bootstrap interval."""
    tx, ty = _times(x), _times(y)
    mx, my = km_median(*tx), km_median(*ty)
    ratio = speedup(ty, tx, 2000, seed)
    p = logrank_p(ty, tx, seed=seed)
    effect = (f"KM median {mx.fmt()} ({sum(tx[1])} of {len(x)} reach) against {my.fmt()} "
              f"({sum(ty[1])} of {len(y)}); speed-up {ratio.fmt('{:.2f}')} (percentile bootstrap)")
    vx, vy = (v.value if math.isfinite(v.value) else math.inf for v in (mx, my))
    value = 0.0 if math.isinf(vx) and math.isinf(vy) else vy - vx  # > 0: x reaches it sooner
    return Endpoint("faster", effect, value, +1, p)


def _fig7_algorithms() -> list[str]:
    """Fig. 7's algorithms in the order its preset sweeps them (buv/conf/experiment/fig7.yaml)."""
    import yaml

    from buv.conf import CONF_DIR

    params = yaml.safe_load((CONF_DIR / "experiment" / "fig7.yaml").read_text())["hydra"]["sweeper"]
    return [a.strip() for a in str(params["params"]["+fig7_algo"]).split(",")]


def _both_arms(by: dict) -> list[str]:
    """Fig. 7's algorithms (its sweep's order) with runs of both supervision arms in ``by``."""
    return [a for a in _fig7_algorithms() if (a, True) in by and (a, False) in by]


def _fig7(by: dict, seed: int, rerun: Sequence[str]) -> list[Claim]:
    """Fig. 7's rows from its runs by arm (``fig7/``), one per algorithm with both arms;
    ``rerun``: those that also have rows at eq. 18's schedule (``_fig7_schedule``)."""
    algos = _both_arms(by)
    claims = []
    for i, algo in enumerate(algos):
        pid, none = by[(algo, True)], by[(algo, False)]
        paper = (f"Indirect (PID) supervision makes {algo.upper()} converge faster and end with "
                 "fewer total costs and control steps (Fig. 7, Sec. V)" if i == 0 else
                 f"The same for {algo.upper()} (Fig. 7)")
        schedule = ("eq. 18's schedule: the rows after Gompertz's" if algo in rerun
                    else "not rerun at eq. 18's schedule")
        claim = Claim(
            str(i + 1), paper, f"{algo.upper()}, supervision pid against none (per-frame decay "
            f"0.99997: far stronger than eq. 18's 0.999 per step; {schedule}); 180k frames "
            "(paper 1.2M); held-out test, 64 random starts",
            f"{len(pid)} + {len(none)} seeds", [
                _faster(pid, none, seed),
                _diff("reward", pid, none, "cumulative_reward", +1, "{:+.1f}", seed),
                _diff("steps", pid, none, "control_steps", -1, "{:+.1f}", seed)]).adjust()
        claim.note = _failures(pid, none)
        claims.append(claim)
    claims.append(_beats_pid(by, algos, seed))
    return claims


def _failures(pid: Sequence[Run], none: Sequence[Run]) -> str:
    """The runs that failed outright (their kept policy succeeds from none of the held-out
    starts), per arm, with exact intervals and Fisher's exact test (a note, not in the row's
    family: the paper claims nothing about it); "" when no run failed."""
    failed = {arm: sorted(r.seed for r in rs if _test(r, "success_rate") == 0.0)
              for arm, rs in (("supervised", pid), ("unsupervised", none))}
    if not any(failed.values()):
        return ""

    def part(arm: str, rs: Sequence[Run]) -> str:
        seeds = failed[arm]
        lo, hi = clopper_pearson(len(seeds), len(rs))
        which = f"seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}; " if seeds else ""
        return f"{arm} {len(seeds)} of {len(rs)} ({which}{lo:.3f}-{hi:.3f})"

    p = fisher_p(len(failed["supervised"]), len(pid), len(failed["unsupervised"]), len(none))
    return ("Runs whose kept policy succeeds from none of the held-out starts, with 95% exact "
            f"(Clopper-Pearson) intervals: {part('supervised', pid)}, "
            f"{part('unsupervised', none)}; Fisher's exact p = {fmt_p(p)} (not in the row's family)")


def _by_arm(runs: Sequence[Run]) -> dict[tuple[str, bool | None], list[Run]]:
    by: dict[tuple[str, bool | None], list[Run]] = {}
    for r in runs:
        by.setdefault((r.algo, r.supervised), []).append(r)
    return by


def _fig7_schedule(root: Path, seed: int, first: int, frame_by: dict, step_by: dict
                   ) -> list[Claim]:
    """Fig. 7's supervised arms rerun at eq. 18's schedule (``supervision=pid_per_step``: PRO_0 x
    0.999 per training step; ``fig7_schedule/``, ``step_by``) against the unsupervised runs of
    Fig. 7's rows (``frame_by``: the same runs, filed in both dirs), and beside them the speed-up
    at each schedule."""
    rows, algos = _both_arms(frame_by), _both_arms(step_by)
    if not algos:
        raise ReportError(f"{root / 'fig7_schedule'}: no algorithm with runs of both supervision arms")
    claims = []
    for algo in algos:
        if algo not in rows:
            raise ReportError(f"{root / 'fig7_schedule'}: {algo} has no Fig. 7 row in {root / 'fig7'}")
        step, none, frame = step_by[(algo, True)], step_by[(algo, False)], frame_by[(algo, True)]
        t_step, t_none, t_frame = _times(step), _times(none), _times(frame)
        ratios = {name: speedup(t_none, t, 2000, seed).fmt("{:.2f}")
                  for name, t in (("per step", t_step), ("per frame", t_frame))}
        claims.append(Claim(
            str(first + len(claims)), f"The same for {algo.upper()} at eq. 18's schedule, PRO_t = "
            "PRO_0 x 0.999^t over training steps (Fig. 7, eq. 18)",
            f"{algo.upper()}, supervision pid_per_step against none (the unsupervised runs of row "
            f"{rows.index(algo) + 1}); 180k frames (paper 1.2M); held-out test, 64 "
            "random starts", f"{len(step)} + {len(none)} seeds", [
                _faster(step, none, seed),
                _diff("reward", step, none, "cumulative_reward", +1, "{:+.1f}", seed),
                _diff("steps", step, none, "control_steps", -1, "{:+.1f}", seed)],
            note=f"The speed-up over no supervision by schedule (KM medians of frames to 90% "
                 f"validation success): per training step {km_median(*t_step).fmt()} frames, "
                 f"{ratios['per step']}; per frame {km_median(*t_frame).fmt()}, "
                 f"{ratios['per frame']}").adjust())
    return claims


def _fig7_budget(root: Path, seed: int, first: int, frame_by: dict, rows_180k: Sequence[Claim]
                 ) -> list[Claim]:
    """Fig. 7's rows rerun at the paper's budget (``fig7_1200k/``: the same preset, 1.2M frames),
    one per algorithm with both arms, each beside the verdicts of its 180k-frame row
    (``rows_180k``: ``_fig7``'s claims from ``frame_by``)."""
    if not (root / "fig7_1200k").is_dir():
        return []
    by = _by_arm(find_runs(root / "fig7_1200k"))
    rows, claims = _both_arms(frame_by), []
    for algo in _both_arms(by):
        pid, none = by[(algo, True)], by[(algo, False)]
        frames = {int(r.frames_done) for r in pid + none}
        claim = Claim(
            str(first + len(claims)), f"The same for {algo.upper()} at the paper's budget (Fig. 7)",
            (f"as row {rows.index(algo) + 1} (the same preset and schedule), " if algo in rows
             else "Fig. 7's preset, ")
            + f"{'/'.join(f'{f:,}' for f in sorted(frames))} frames (paper 1.2M steps)",
            f"{len(pid)} + {len(none)} seeds", [
                _faster(pid, none, seed),
                _diff("reward", pid, none, "cumulative_reward", +1, "{:+.1f}", seed),
                _diff("steps", pid, none, "control_steps", -1, "{:+.1f}", seed)]).adjust()
        if algo in rows:
            short = rows_180k[rows.index(algo)]
            was = {e.name: e.verdict() for e in short.endpoints}
            changed = [e.name for e in claim.endpoints if e.verdict() != was[e.name]]
            claim.note = (f"At 180k frames (row {short.key}): "
                          + "; ".join(f"{k}: {v}" for k, v in was.items())
                          + (f"; changed with the budget: {', '.join(changed)}" if changed
                             else "; no verdict changed with the budget"))
        if failed := _failures(pid, none):
            claim.note = f"{claim.note}. {failed}" if claim.note else failed
        claims.append(claim)
    return claims


def _beats_pid(by: dict, algos: list[str], seed: int) -> Claim:
    ends = []
    for algo in algos:
        rs = by[(algo, True)]
        gap = [_test(r, "cumulative_reward") - float(r.held_out()["pid"]["test"]["cumulative_reward"])
               for r in rs]
        d = signflip(gap, seed=seed)
        ends.append(Endpoint(algo.upper(), f"{d.fmt('{:+.1f}')} (seeds {min(gap):+.1f} to "
                                           f"{max(gap):+.1f})", d.value, +1, d.p))
    return Claim(str(len(algos) + 1), "Supervision trains the actor \"until it surpasses the supervisory "
                 "controller\" (Sec. IV)", "held-out test reward of the supervised policies minus "
                 "the (deterministic) PID's on the same 64 starts; 180k frames",
                 "5 seeds each", ends,
                 note="At 5 seeds a sign-flip test cannot go below 0.0625 and its 95% interval is "
                 "unbounded: the per-seed range is the evidence").adjust()


def _table2(root: Path, seed: int) -> list[Claim]:
    groups = groups_of(find_runs(root / "table2"))

    def method(i: int) -> list[Run]:  # methods 4 and 5 as Table I defines them (FA = 10, FQ = 1)
        label = f"+table2_method=method{i}"
        if label not in groups:
            raise ReportError(f"{root / 'table2'}: no runs of {label!r} (found {sorted(groups)})")
        return groups[label]

    m = {i: method(i) for i in range(1, 6)}
    first_def = ("methods 4 and 5 with method 3's asynchronous targets (FA = 10, FQ = 1), as "
                 "Table I gives them (their first run at periodic FA = 2 is in the Table II report)")
    best = []
    for other in (4, 3, 2, 1):
        best += [_diff(f"5-{other} reward", m[5], m[other], "cumulative_reward", +1, "{:+.1f}", seed),
                 _diff(f"5-{other} steps", m[5], m[other], "control_steps", -1, "{:+.1f}", seed)]
    claims = [Claim(
        "5", "Method 5 (PER + asynchronous targets + supervision, no noise) has the most reward "
        "and fewest control steps of Table I's five; method 4 slightly lower (Table II)",
        f"DDPG, 180k frames, held-out test; {first_def}", "5 seeds a method", best,
        note=f"With 5 seeds a family of {len(best)} exact tests cannot go below "
        f"{len(best)} x 2/252 = {len(best) * 2 / 252:.3f}").adjust()]
    for key, x, y, paper in (
            ("6", 2, 1, "Prioritized replay + noise (method 2) improves on plain DDPG (method 1): "
                        "Table II's 13.37 against 13.01 reward, 63 against 66 steps"),
            ("7", 3, 1, "Target networks updated with different periods (method 3: FA = 10, "
                        "FQ = 1) help over soft updates (method 1)")):
        claims.append(Claim(key, paper, "DDPG, 180k frames, held-out test", "5 + 5 seeds", [
            _diff("reward", m[x], m[y], "cumulative_reward", +1, "{:+.1f}", seed),
            _diff("steps", m[x], m[y], "control_steps", -1, "{:+.1f}", seed)]).adjust())
    sup, unsup = m[4] + m[5], m[1] + m[2] + m[3]
    claims.append(Claim(
        "8", "(ours, from Table II's pattern) the supervised methods beat the unsupervised ones",
        f"methods 4 and 5 pooled against 1, 2 and 3 pooled; {first_def}",
        f"{len(sup)} + {len(unsup)} seeds", [
            _faster(sup, unsup, seed),
            _diff("reward", sup, unsup, "cumulative_reward", +1, "{:+.1f}", seed),
            _diff("steps", sup, unsup, "control_steps", -1, "{:+.1f}", seed)],
        note="Against method 3 alone each supervised method gains reward and steps at raw p "
             "0.008-0.016 (Table II report), which does not stand after Holm over that report's "
             "family").adjust())
    return claims


# --- evaluation-only studies -----------------------------------------------------------------------
def _paired(df, metric: str, m: int, seed: int, spec: str, want: int, name: str,
            baseline: str | None = None, factor: str | None = None) -> Endpoint:
    """policy minus ``baseline`` (same condition) or ``factor`` on minus off (policy), paired by
    unit and episode: the estimate and its two-level bootstrap interval at 1 - ALPHA/m."""
    from buv.experiments.studies import _matrix, _unit_means, paired_bootstrap
    from buv.seeding import RunSeeds

    pol = df[df.controller == "policy"]
    if baseline is not None:
        d = _matrix(pol, metric) - _matrix(df[df.controller == baseline], metric)
        x_mean, y_mean = pol[metric].mean(), df.loc[df.controller == baseline, metric].mean()
    else:
        on, off = pol[pol[factor]], pol[~pol[factor]]
        d = _matrix(on, metric) - _matrix(off, metric)
        x_mean, y_mean = on[metric].mean(), off[metric].mean()
    rng = RunSeeds(seed).numpy_generator("claims.bootstrap")
    est, lo, hi = paired_bootstrap(d, rng, 2000, confidence=1 - ALPHA / m)
    per = _unit_means(d)
    per = per[np.isfinite(per)]
    agree = int((np.sign(per) == np.sign(est)).sum())
    plain = spec.replace("+", "")
    effect = (f"{plain.format(y_mean)} -> {plain.format(x_mean)}, {spec.format(est)} "
              f"[{spec.format(lo)}, {spec.format(hi)}] ({agree} of {per.size} seeds this way)")
    return Endpoint(name, effect, est, want, low=lo, high=hi)


def _table3(root: Path, seed: int) -> Claim:
    from buv.experiments.studies import _read

    _, df = _read(root / "table3")
    conds = [f"{kind} {schedule} std {std}" for kind, std in (("state", 50), ("control", 0.5))
             for schedule in ("p0.05x4", "p0.25x4", "every")]
    ends = [_paired(df[df.condition == c], "cumulative_reward", len(conds), seed, "{:+.1f}", +1,
                    c, baseline="pid") for c in conds]
    claim = Claim(
        "9", "Under disturbance (state noise 50 mm, control noise 0.5) the PID degrades badly "
        "while the actor is barely affected (Table III)",
        "the paper states no schedule (how often, how long): each of ours is a condition; the "
        "five supervised DDPG policies of claim 1 against the tuned PID on the same 32 episodes "
        "from (800, +-200) mm, 600 steps; reward, PID -> policy", "5 policies x 32 episodes",
        ends, interval_family=True)
    seen = [e.name for e in ends if e.verdict() == "**supported**"]
    unseen = [e.name for e in ends if e.verdict() != "**supported**"]
    claim.note = (f"The ordering (the PID worse than the policy) holds at {'; '.join(seen) or 'no schedule'}"
                  f" (pN x4: noise events that start with probability N a step and last 4 steps); "
                  f"not at {'; '.join(unseen) or 'any other'}. Only the ordering: the "
                  "magnitudes are our plant's, not the paper's (its PID 416 steps and -94 reward "
                  "against the actor's 56 and +24)")
    return claim


def _gompertz(root: Path, seed: int) -> Claim:
    from buv.experiments.studies import _read

    _, df = _read(root / "gompertz")
    g = df[df.condition == "static-random"]
    spec = [("tv_per_step", "command TV / step", "{:+.3f}", -1),
            ("reversals_per_step", "reversals / step", "{:+.3f}", -1),
            ("err_mean_mm", "error after settling [mm]", "{:+.2f}", -1),
            ("hold_fraction", "hold", "{:+.3f}", +1),
            ("success", "success", "{:+.2f}", +1)]
    ends = [_paired(g, k, len(spec), seed, fmt, want, name, factor="gompertz")
            for k, name, fmt, want in spec]
    claim = Claim(
        "10", "The Gompertz shaping (eq. 21) improves control stability and reduces fluctuation "
        "(Sec. VII-A)", "the five supervised DDPG policies of claim 1, 64 random static starts, "
        "shaping off -> on, paired by episode", "5 policies x 64 episodes", ends,
        interval_family=True)
    by = {v: [e.name for e in ends if e.verdict() == v]
          for v in ("**supported**", "**contradicted**", "not separated")}
    claim.note = ("Smoother: " + (", ".join(by["**supported**"]) or "none")
                  + "; the stability the paper names is contradicted by "
                  + (", ".join(by["**contradicted**"]) or "none")
                  + (f"; not separated: {', '.join(by['not separated'])}"
                     if by["not separated"] else ""))
    return claim


MOVING = ("line", "random_walk", "push_line")  # Section VII's moving targets


def _section7(root: Path, seed: int, first: int) -> list[Claim]:
    """Section VII on the moving targets, from the evaluation-only studies of ``section7/``: the
    paper's static-trained policy (``static``: Fig. 7's DDPG + PID arm) against the tuned PID, and,
    where committed, ours (``residual``: ``experiment=residual``) against each PID of its study."""
    from buv.experiments.studies import _read

    claims = []
    for sub, paper, setting in (
            ("static", "The trained policy tracks moving targets (a line, a random walk, a moving "
             "target while the vehicle is pushed) better than the PID (Sec. VII)",
             "the paper's static-trained policy (Fig. 7's DDPG + PID arm); held-out random "
             "starts per target, 400 steps, shaping off; reward, PID -> policy"),
            ("residual", "(ours) The same for the PID plus a learned correction",
             "`experiment=residual` (trained with CrossQ on static and line targets, 3 : 1; "
             "inside the env a PID retuned for the moving targets, `pid_family`'s choice on the "
             "validation stream, to which the policy adds a correction of up to the whole fin "
             "range); the same episodes")):
        if not (root / "section7" / sub / "study.json").is_file():
            continue
        study, df = _read(root / "section7" / sub)
        bases = [b for b in study["comparison"]["baselines"] if b in set(df["controller"])]
        kx, kr = study["config"].get("stiffness"), study["config"].get("yaw_stiffness")
        gains = (f"its P and D gains x{kx:g}" if kr is None or kr == kx else
                 f"its surge loop's P and D x{kx:g} and its yaw loop's x{kr:g}") if kx else ""
        setting += "; against the tuned PID" + (
            f" and `pid-stiff` ({gains}, chosen on the validation stream"
            + ("; the PID inside the policy's env" if sub == "residual" and kr is not None else "")
            + ")" if "pid-stiff" in bases else "")
        pairs = [(c, b) for b in bases for c in MOVING]
        ends = [_paired(df[df.condition == c], "cumulative_reward", len(pairs), seed, "{:+.1f}",
                        +1, c if len(bases) == 1 else f"{c} vs {b}", baseline=b)
                for c, b in pairs]
        pol = df[(df.controller == "policy") & (df.condition == MOVING[0])]
        claim = Claim(str(first + len(claims)), paper, setting,
                      f"{pol['unit'].nunique()} policies x {pol.groupby('unit').size().iloc[0]} "
                      "episodes", ends, interval_family=True)
        won = [e.name for e in ends if e.verdict() == "**supported**"]
        claim.note = (f"The policy ahead on: {', '.join(won) or 'none'}; the full per-condition "
                      "table and the per-seed goal: the study's table.md")
        claims.append(claim)
    return claims


# --- the table -------------------------------------------------------------------------------------
def build_claims(results: str | Path, seed: int = 0) -> str:
    """The claims table (markdown) from ``results`` (``docs/results``: fig7, table2, table3,
    gompertz, fig7_schedule; section7's studies and fig7_1200k where committed)."""
    root = Path(results)
    for sub in ("fig7", "table2", "table3", "gompertz", "fig7_schedule"):
        if not (root / sub).is_dir():
            raise ReportError(f"{root}: no {sub}/ (the committed raw results of each experiment)")
    frame_by, step_by = (_by_arm(find_runs(root / d)) for d in ("fig7", "fig7_schedule"))
    claims = [*_fig7(frame_by, seed, _both_arms(step_by)), *_table2(root, seed),
              _table3(root, seed), _gompertz(root, seed)]
    claims += _fig7_schedule(root, seed, len(claims) + 1, frame_by, step_by)
    claims += _section7(root, seed, len(claims) + 1)
    claims += _fig7_budget(root, seed, len(claims) + 1, frame_by, claims[:len(_both_arms(frame_by))])
    lines = [f"# Claims, recomputed from `{root}`", "",
             f"Built by `python -m buv.report.claims {root}` from the committed raw results alone "
             "(`buv/report/claims.py` says which test each row uses). A row's family is its "
             "endpoints; each verdict uses the Holm-adjusted p (or, for the evaluation studies, "
             "the Bonferroni-level interval) of that family.", "", *HEADER,
             *(c.row() for c in claims)]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m buv.report.claims",
                                description="The claims table of docs/results.md, recomputed.")
    p.add_argument("results", nargs="?", default="docs/results", help="docs/results")
    p.add_argument("--out", default=None, help=f"where to write it (default: <results>/{CLAIMS_FILE})")
    p.add_argument("--seed", type=int, default=0, help="resampling seed (0)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        table = build_claims(a.results, a.seed)
    except ReportError as err:
        print(f"claims error: {err}", file=sys.stderr)
        return 2
    out = Path(a.out) if a.out else Path(a.results) / CLAIMS_FILE
    out.write_text(table)
    print(table, end="")
    log.info("wrote %s", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
