"""Grid search of the PID supervisor's gains on the static target from the paper's four starts.

    python -m buv.experiments.tune_pid [--chunk 16384] [--top 10] [--threads 1]

Every candidate gain set drives four vehicles (one per paper start: (300, +-200) and (800, +-200) mm,
heading pi, target at the origin) and all candidates run together as one big batch of
``BUVTrackingEnv`` with a per-vehicle gain tensor in ``PIDSupervisor``. A candidate is *valid* when,
from every start, the target reaches tolerance (15 mm around P_c) within the 200-step episode, the
episode is never terminated by losing the target, and after first reaching tolerance the target is
in tolerance for >= 95% of the remaining steps (``buv.evaluation``'s success, with its definitions
of reached, control steps and hold fraction). Valid candidates are ranked by the worst-case, then
the mean, number of control steps to first reach tolerance; ties go first to the sets that are
still valid when their actions are quantised to the fins' 0.1 precision, then to the larger worst
hold fraction, then to the smaller sum of gains. The search runs in stages:

1. a P/D grid of both channels with the integral gains at 0;
2. the integral gains (I_r, I_x) on a grid around the best P/D sets;
3. three rounds of local multiplicative refinement of all six gains around the best sets so far.

The control steps count from the reset: a first entry after the k-th env step counts k. The hold
fraction is taken over the steps from that first entry on (``buv.evaluation``).
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass, replace

import torch
from torchrl.envs import TransformedEnv

from buv.control.pid import GAIN_NAMES, PIDConfig, make_pid
from buv.envs.task import TaskConfig
from buv.envs.tracking import BUVTrackingEnv
from buv.evaluation import HOLD_MIN, outcome
from buv.sim import SimConfig
from buv.transforms.metrics import KEYS as METRIC_KEYS
from buv.transforms.metrics import TrackingMetrics

NUM_STARTS = 4
MAX_STEPS = 200


@dataclass
class Evaluation:
    """Per candidate (rows) and start (columns): control steps to first reach tolerance (``inf``
    if never), hold fraction from it on, whether the episode was ever terminated, success."""

    gains: torch.Tensor  # [G, 6]
    steps: torch.Tensor  # [G, 4] float (inf when never reached)
    hold: torch.Tensor  # [G, 4] fraction of the steps from the first reach on that are in tolerance
    terminated: torch.Tensor  # [G, 4] bool
    success: torch.Tensor  # [G, 4] bool: buv.evaluation's success (reached, held, never lost)

    @property
    def valid(self) -> torch.Tensor:
        """[G] the candidate succeeds from every start."""
        return self.success.all(-1)

    def cat(self, other: Evaluation) -> Evaluation:
        fields = ("gains", "steps", "hold", "terminated", "success")
        return Evaluation(*(torch.cat((getattr(self, f), getattr(other, f))) for f in fields))

    def ranking(self, robust: torch.Tensor | None = None) -> torch.Tensor:
        """Indices of the valid candidates, best first: by worst-case, then mean, control steps;
        ties go to the candidates flagged in ``robust`` [G] bool (if given), then to the larger
        worst hold fraction, then to the smaller sum of gains."""
        idx = self.valid.nonzero().squeeze(-1)
        if idx.numel() == 0:
            return idx
        steps, hold, g = self.steps[idx], self.hold[idx], self.gains[idx]
        keys = [g.sum(-1), -hold.min(-1).values]
        if robust is not None:
            keys.append(-robust[idx].float())
        keys += [steps.mean(-1), steps.max(-1).values]
        order = torch.arange(idx.numel())
        for k in keys:  # stable sorts, least significant key first
            order = order[torch.sort(k[order], stable=True).indices]
        return idx[order]


def quantize(action: torch.Tensor) -> torch.Tensor:
    """The fins' 0.1 precision: round to the nearest 0.1, halves away from zero."""
    return torch.sign(action) * torch.floor(action.abs() * 10.0 + 0.5) / 10.0


def evaluate(gains: torch.Tensor, config: PIDConfig | None = None, sim: SimConfig | None = None,
             task: TaskConfig | None = None, max_steps: int = MAX_STEPS, chunk: int = 16384,
             quantized: bool = False) -> Evaluation:
    """Run every gain set of ``gains`` [G, 6] from the four fixed starts for ``max_steps``."""
    config = PIDConfig() if config is None else config
    sim = SimConfig() if sim is None else sim
    task = TaskConfig() if task is None else task
    task = replace(task, start=replace(task.start, mode="fixed"), max_steps=max_steps)
    if len(task.start.fixed_mm) != NUM_STARTS:
        raise ValueError(f"task.start.fixed_mm has {len(task.start.fixed_mm)} starts; expected 4")
    gains = torch.as_tensor(gains, dtype=torch.float32).reshape(-1, 6)
    per = max(1, chunk // NUM_STARTS)
    out = None
    for lo in range(0, gains.shape[0], per):
        ev = _evaluate_chunk(gains[lo:lo + per], config, sim, task, max_steps, quantized)
        out = ev if out is None else out.cat(ev)
    return out


@torch.no_grad()
def _evaluate_chunk(gains, config, sim, task, max_steps, quantized) -> Evaluation:
    g = gains.shape[0]
    n = g * NUM_STARTS  # vehicle i: candidate i // 4, start i % 4
    env = TransformedEnv(BUVTrackingEnv(sim=sim, task=task, num_envs=n, seed=0, check_actions=False),
                         TrackingMetrics())
    pid = make_pid(config, sim, task, out_key="action",
                   gains=gains.repeat_interleave(NUM_STARTS, 0))
    td = env.reset()
    td.set("pid_state", torch.zeros(n, pid.state_dim))
    term = torch.zeros(n, 1, dtype=torch.bool)
    for _ in range(max_steps):
        pid(td)
        if quantized:
            td.set("action", quantize(td.get("action")))
        nxt = env._step(td)  # the raw hook: no per-step spec checks on this large batch
        term |= nxt.get("terminated")
        td = nxt.select("target_body", *METRIC_KEYS).set("pid_state", td.get(("next", "pid_state")))
    nxt.set("terminated", term)  # lost at any step (the env is never reset here)
    o = outcome(nxt, HOLD_MIN)
    steps = torch.nan_to_num(o["control_steps"], nan=math.inf)
    return Evaluation(gains, *(x.reshape(g, NUM_STARTS) for x in (
        steps, o["hold_fraction"], o["lost"], o["success"])))


def grid(*axes) -> torch.Tensor:
    return torch.tensor(list(itertools.product(*axes)), dtype=torch.float32)


# --- search space ---------------------------------------------------------------------------------
P_R = [1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16]  # [1/rad]
D_R = [0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 17, 20]  # [s/rad]
P_X = [5, 8, 10, 12, 15, 18, 21, 25, 30, 35, 40, 50, 60]  # [1/m]
D_X = [0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 60, 70, 80]  # [s/m]
I_R = [0, 0.05, 0.1, 0.25, 0.5, 1, 2]  # [1/(rad s)]
I_X = [0, 0.1, 0.25, 0.5, 1, 2, 4, 8]  # [1/(m s)]
REFINE = ([0.8, 1.0, 1.25], [0.9, 1.0, 1.11], [0.95, 1.0, 1.05])  # multiplicative steps, per round
SMALL = (0.1, 0.05, 0.02)  # per round: the non-zero value tried in place of a zero I gain [x I grid]
PROTOTYPE = [4.0, 0.0, 4.0, 15.0, 0.0, 20.0]  # the first prototype's PID [Pr, Ir, Dr, Px, Ix, Dx]


def _refine(center: torch.Tensor, factors, small: float) -> torch.Tensor:
    """Every combination of scaling each gain by ``factors``; a zero gain tries 0 and ``small``
    (times 1 for I_r, 4 for I_x)."""
    axes = []
    for k in range(6):
        c = float(center[k])
        if c == 0:
            axes.append([0.0, small * (4.0 if k == 4 else 1.0)])
        else:
            axes.append([c * f for f in factors])
    return grid(*axes)


def _unique(g: torch.Tensor) -> torch.Tensor:
    return torch.unique(torch.round(g * 1e4) / 1e4, dim=0)


def fmt_gains(g) -> str:
    return "[" + ", ".join(f"{float(v):g}" for v in g) + "]"


def print_table(ev: Evaluation, idx: torch.Tensor, title: str,
                robust: torch.Tensor | None = None) -> None:
    print(title)
    print(f"{'rank':>4}  {'P_r':>6} {'I_r':>6} {'D_r':>6} {'P_x':>6} {'I_x':>6} {'D_x':>6}  "
          f"{'worst':>5} {'mean':>6}  {'steps per start':<18} {'min hold':>8} {'q-valid':>7}")
    for r, i in enumerate(idx.tolist(), 1):
        g = ev.gains[i].tolist()
        st = ev.steps[i]
        per = ",".join(f"{int(s)}" if math.isfinite(s) else "-" for s in st.tolist())
        print(f"{r:>4}  " + " ".join(f"{v:>6.3g}" for v in g)
              + f"  {st.max().item():>5.0f} {st.mean().item():>6.2f}  {per:<18} "
              f"{ev.hold[i].min().item():>8.3f} "
              f"{('yes' if robust[i] else 'no') if robust is not None else '':>7}")


def print_detail(ev: Evaluation, i: int, label: str, starts_mm) -> None:
    print(f"{label}: gains [Pr, Ir, Dr, Px, Ix, Dx] = {fmt_gains(ev.gains[i])}, "
          f"valid={bool(ev.valid[i])}")
    for k, (x, y) in enumerate(starts_mm):
        s = ev.steps[i, k].item()
        s_txt = f"{int(s):>3d}" if math.isfinite(s) else "never"
        print(f"    start ({x:.0f}, {y:+.0f}) mm: control steps {s_txt}, "
              f"hold fraction {ev.hold[i, k].item():.3f}, terminated {bool(ev.terminated[i, k])}")


def main(argv: list[str] | None = None) -> PIDConfig:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--chunk", type=int, default=16384, help="vehicles simulated per batch")
    ap.add_argument("--choose-hold", type=float, default=1.0,
                    help="choose the fastest valid set whose worst hold fraction is at least this")
    ap.add_argument("--top", type=int, default=10, help="rows of the results table")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--pd-keep", type=int, default=40, help="P/D sets carried into the I stage")
    ap.add_argument("--refine-keep", type=int, default=8, help="sets refined in each last round")
    ap.add_argument("--robust-keep", type=int, default=200,
                    help="leading sets checked with quantised actions for the tie-break")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    base = PIDConfig()
    starts = TaskConfig().start.fixed_mm
    t0 = time.time()
    seen: Evaluation | None = None

    def run(g: torch.Tensor, name: str) -> Evaluation:
        nonlocal seen
        if seen is not None:  # skip gain sets already evaluated
            known = {tuple(r) for r in torch.round(seen.gains * 1e4).long().tolist()}
            keep = [tuple(r) not in known for r in torch.round(g * 1e4).long().tolist()]
            g = g[torch.tensor(keep, dtype=torch.bool)]
        t = time.time()
        ev = evaluate(g, base, chunk=args.chunk)
        print(f"[{name}] {g.shape[0]} new candidates, {int(ev.valid.sum())} valid, "
              f"{time.time() - t:.1f} s", flush=True)
        seen = ev if seen is None else seen.cat(ev)
        return ev

    ev = run(grid(P_R, [0.0], D_R, P_X, [0.0], D_X), "stage 1: P/D grid, I = 0")
    best_pd = ev.gains[ev.ranking()[:args.pd_keep]]
    run(torch.cat([grid([b[0].item()], I_R, [b[2].item()], [b[3].item()], I_X, [b[5].item()])
                   for b in best_pd]), f"stage 2: I_r x I_x on the best {best_pd.shape[0]} P/D sets")
    for r, (factors, small) in enumerate(zip(REFINE, SMALL, strict=True), 1):
        centers = seen.gains[seen.ranking()[:args.refine_keep]]
        run(_unique(torch.cat([_refine(c, factors, small) for c in centers])),
            f"stage 3.{r}: x{factors[0]:g}..x{factors[-1]:g} around the best {centers.shape[0]}")
    ev = seen
    total = ev.gains.shape[0]
    # Tie-break: among the leaders, prefer gain sets that stay valid with quantised actions.
    lead = ev.ranking()[:args.robust_keep]
    robust = torch.zeros(total, dtype=torch.bool)
    robust[lead] = evaluate(ev.gains[lead], base, chunk=args.chunk, quantized=True).valid
    rank = ev.ranking(robust)
    print(f"\n{total} candidates evaluated ({int(ev.valid.sum())} valid) in "
          f"{time.time() - t0:.1f} s. Valid: reaches tolerance from all 4 starts, never loses the "
          f"target, holds >= {HOLD_MIN:.0%} of the remaining steps of {MAX_STEPS}. Ranked by "
          "worst-case, then mean, control steps; ties: valid with quantised actions (q-valid, "
          f"checked for the leading {lead.numel()}), then worst hold, then smaller gains.\n")
    print_table(ev, rank[:args.top], f"Top {args.top}:", robust)
    if rank.numel() == 0:
        raise SystemExit("no valid gain set found")
    # The fastest valid sets clear the 95% hold rule by less than one step from the far starts,
    # so a small plant change breaks them; by default we choose the fastest set whose hold
    # fraction is at least --choose-hold (1.0: never leaves tolerance once reached).
    steady = rank[ev.hold[rank].min(-1).values >= args.choose_hold]
    best = (steady[0] if steady.numel() else rank[0]).item()
    has_i = (ev.gains[:, 1] > 0) | (ev.gains[:, 4] > 0)
    full = ev.hold.min(-1).values >= 1.0
    for mask, label in ((~has_i, "with I_r = I_x = 0"), (has_i, "with an integral gain > 0"),
                        (full, "that never leaves tolerance once reached (hold = 1)")):
        sub = rank[mask[rank]]
        if sub.numel():
            i = sub[0].item()
            per = ",".join(f"{int(s)}" for s in ev.steps[i].tolist())
            print(f"best {label}: {fmt_gains(ev.gains[i])} -> steps {per}, "
                  f"min hold {ev.hold[i].min().item():.3f}")
    print()
    print_detail(ev, best, "CHOSEN", starts)
    print_detail(evaluate(torch.tensor([PROTOTYPE]), base), 0, "first prototype", starts)
    q = evaluate(ev.gains[best:best + 1], base, quantized=True)
    print("robustness (information only):")
    print_detail(q, 0, "CHOSEN with actions quantised to 0.1, halves away from zero, no Gompertz",
                 starts)
    chosen = replace(base, **dict(zip(GAIN_NAMES, ev.gains[best].tolist(), strict=True)))
    print(f"\nPIDConfig({', '.join(f'{n}={getattr(chosen, n):.4g}' for n in GAIN_NAMES)})")
    print(f"total time {time.time() - t0:.1f} s")
    return chosen


if __name__ == "__main__":
    main()
