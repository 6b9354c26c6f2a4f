"""Measure the plant's manoeuvring figures: the "Measured from the simulator" table of docs/model.md.

    python -m buv.sim.measure

prints a markdown table of top speeds, rise times, spin rate, one-fin turn, coasting and braking,
next to the figures estimated when the parameters were chosen (an independent simulation of the
same coupled model, ``docs/model.md``). Every
figure comes from the batched simulator itself (``BUVSimulator``, RK4 at ``physics_dt``), run with
the control period set equal to ``physics_dt`` so that times are resolved to one RK4 step, and in
float64 so that the figures do not depend on rounding. The commands are constant over each run, so
the zero-order hold over a longer control period would give the same trajectory at its sample times.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import torch

from buv.sim.dynamics import F1, PSI, R, U, V, X, Y
from buv.sim.params import SimConfig
from buv.sim.simulator import BUVSimulator
from buv.sim.target import TargetConfig

Command = torch.Tensor | Callable[[float], torch.Tensor]


def simulate(cmd: Command, duration: float, cfg: SimConfig | None = None,
             init: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Run ``N`` vehicles from rest at the origin, heading 0 (or from the state ``init`` [8, N]) under
    fin commands ``cmd`` ([N, 2], or a function of time returning one) for ``duration`` seconds.
    Returns the sample times [T+1] and the states [T+1, 8, N] (rows of ``buv.sim.dynamics``)."""
    cfg = replace(cfg or SimConfig(), compile=False)
    cfg = replace(cfg, control_dt=cfg.physics_dt)
    first = cmd(0.0) if callable(cmd) else cmd
    n = first.shape[0]
    sim = BUVSimulator(cfg, TargetConfig(), n, dtype=torch.float64)
    sim.reset(torch.ones(n, dtype=torch.bool), torch.zeros(n, 3, dtype=torch.float64))
    if init is not None:
        sim.state = init.to(torch.float64).clone()
    dt = cfg.physics_dt
    steps = round(duration / dt)
    states = [sim.state.clone()]
    for k in range(steps):
        a = cmd(k * dt) if callable(cmd) else cmd
        sim.step(a.to(torch.float64))
        states.append(sim.state.clone())
    times = torch.arange(steps + 1, dtype=torch.float64) * dt
    return times, torch.stack(states)


def crossing_time(times: torch.Tensor, series: torch.Tensor, level: float) -> float:
    """First time ``series`` [T] reaches ``level`` (upward crossing if it starts below, downward
    if above), linearly interpolated between samples; ``nan`` if it never does."""
    above = series >= level if series[0] < level else series <= level
    idx = torch.nonzero(above)
    if idx.numel() == 0:
        return math.nan
    i = int(idx[0])
    if i == 0:
        return float(times[0])
    s0, s1 = float(series[i - 1]), float(series[i])
    frac = (level - s0) / (s1 - s0) if s1 != s0 else 0.0
    return float(times[i - 1] + frac * (times[i] - times[i - 1]))


def interp(times: torch.Tensor, series: torch.Tensor, t: float) -> float:
    """``series`` [T] at time ``t`` by linear interpolation."""
    dt = float(times[1] - times[0])
    i = min(int(t / dt), len(times) - 2)
    frac = (t - float(times[i])) / dt
    return float(series[i] + frac * (series[i + 1] - series[i]))


def measure(cfg: SimConfig | None = None) -> dict[str, float]:
    """Every figure of the table, in SI-friendly display units (mm/s, deg/s, s, m)."""
    cfg = cfg or SimConfig()
    out: dict[str, float] = {}

    # Top speeds with both fins equal; 120 s is > 10 linear time constants m11 / |X_u| at low speed.
    freqs = (1.0, 0.5, 0.2, 0.1)
    cmd = torch.tensor([[f, f] for f in freqs], dtype=torch.float64)
    t, s = simulate(cmd, 120.0, cfg)
    for j, f in enumerate(freqs):
        out[f"top_speed_{f}"] = 1000 * float(s[-1, U, j])
    u_top = float(s[-1, U, 0])
    out["rise63"] = crossing_time(t, s[:, U, 0], 0.63 * u_top)
    out["rise90"] = crossing_time(t, s[:, U, 0], 0.90 * u_top)
    out["fin63"] = crossing_time(t, s[:, F1, 0], 1 - math.exp(-1))
    top_state = s[-1, :, :1].clone()  # steady state at f = (1, 1), fins at 1 ...
    top_state[X:PSI + 1] = 0.0  # ... moved back to the origin

    # Spin in place and the one-fin turn.
    cmd = torch.tensor([[1.0, -1.0], [1.0, 0.0]], dtype=torch.float64)
    t, s = simulate(cmd, 120.0, cfg)
    out["spin_rate"] = math.degrees(float(s[-1, R, 0]))
    out["spin_u"] = 1000 * float(s[:, U, 0].abs().max())
    out["turn90"] = crossing_time(t, s[:, PSI, 0], math.pi / 2)
    u1, v1, r1 = float(s[-1, U, 1]), float(s[-1, V, 1]), float(s[-1, R, 1])
    out["one_fin_u"] = 1000 * u1
    out["one_fin_v"] = 1000 * v1
    out["one_fin_r"] = math.degrees(r1)
    out["one_fin_radius"] = math.hypot(u1, v1) / abs(r1)

    # Coasting (fins commanded off) and braking (both fins reversed) from the top-speed state.
    cmd = torch.tensor([[0.0, 0.0], [-1.0, -1.0]], dtype=torch.float64)
    t, s = simulate(cmd, 20.0, cfg, init=top_state.expand(-1, 2))
    out["coast_10s"] = interp(t, s[:, X, 0], 10.0)
    out["coast_u_10s"] = 1000 * interp(t, s[:, U, 0], 10.0)
    stop = crossing_time(t, s[:, U, 1], 0.0)
    out["stop_time"] = stop
    out["stop_distance"] = interp(t, s[:, X, 1], stop)
    out["max_abs_y"] = float(s[:, Y].abs().max())  # both runs must stay on the x axis
    out.update(random_peaks(cfg))
    return out


def random_peaks(cfg: SimConfig, n: int = 4096, seconds: float = 100.0,
                 seed: int = 0) -> dict[str, float]:
    """Largest abs(u), abs(v), abs(r) over ``n`` random command sequences at the control period of
    ``cfg``: each vehicle holds a command (bang-bang in {-1, 0, 1} for 70 % of them, else uniform
    in [-1, 1]) for a random time, switching with a per-step probability from 0.01 to 1."""
    g = torch.Generator().manual_seed(seed)
    sim = BUVSimulator(replace(cfg, compile=False), TargetConfig(), n, dtype=torch.float64)
    sim.reset(torch.ones(n, dtype=torch.bool), torch.zeros(n, 3, dtype=torch.float64))
    p_switch = 10 ** (-2 * torch.rand(n, generator=g, dtype=torch.float64))
    bang = torch.rand(n, generator=g) < 0.7
    cmd = torch.zeros(n, 2, dtype=torch.float64)
    peak = torch.zeros(3, dtype=torch.float64)
    for _ in range(round(seconds / cfg.control_dt)):
        new = torch.where(bang[:, None],
                          torch.randint(-1, 2, (n, 2), generator=g).to(torch.float64),
                          2 * torch.rand(n, 2, generator=g, dtype=torch.float64) - 1)
        cmd = torch.where((torch.rand(n, generator=g, dtype=torch.float64) < p_switch)[:, None],
                          new, cmd)
        sim.step(cmd)
        peak = torch.maximum(peak, sim.state[U:R + 1].abs().amax(1))
    return {"peak_u": 1000 * float(peak[0]), "peak_v": 1000 * float(peak[1]),
            "peak_r": float(peak[2])}


# (key, quantity, unit, figure estimated when the parameters were chosen, format)
ROWS = (
    ("top_speed_1.0", "top speed, f = (1, 1)", "mm/s", "146", "{:.1f}"),
    ("top_speed_0.5", "top speed, f = (0.5, 0.5)", "mm/s", "59", "{:.1f}"),
    ("top_speed_0.2", "top speed, f = (0.2, 0.2)", "mm/s", "14", "{:.1f}"),
    ("top_speed_0.1", "top speed, f = (0.1, 0.1)", "mm/s", "3.8", "{:.2f}"),
    ("rise63", "time to 63 % of top speed from rest, f = (1, 1)", "s", "3.3", "{:.2f}"),
    ("rise90", "time to 90 % of top speed from rest, f = (1, 1)", "s", "6.1", "{:.2f}"),
    ("fin63", "fin frequency at 63 % of a step (fin lag)", "s", "0.5", "{:.2f}"),
    ("spin_rate", "spin rate in place, f = (1, -1)", "deg/s", "22", "{:.2f}"),
    ("turn90", "90 deg turn from rest, f = (1, -1)", "s", "6.4", "{:.2f}"),
    ("spin_u", "largest abs(u) while spinning, f = (1, -1)", "mm/s", "0", "{:.2g}"),
    ("one_fin_u", "one fin, f = (1, 0): surge speed u", "mm/s", "50", "{:.1f}"),
    ("one_fin_v", "one fin, f = (1, 0): sway speed v", "mm/s", "-", "{:.1f}"),
    ("one_fin_r", "one fin, f = (1, 0): turn rate r (to starboard)", "deg/s", "17.5", "{:.2f}"),
    ("one_fin_radius", "one fin, f = (1, 0): turn radius sqrt(u^2+v^2)/abs(r)", "m", "0.19",
     "{:.3f}"),
    ("coast_10s", "coasting distance in 10 s from top speed, fins commanded to 0", "m", "0.60",
     "{:.3f}"),
    ("coast_u_10s", "speed after those 10 s of coasting", "mm/s", "-", "{:.1f}"),
    ("stop_time", "stopping time, both fins reversed to -1 from top speed", "s", "3.0", "{:.2f}"),
    ("stop_distance", "stopping distance, same manoeuvre", "m", "0.23", "{:.3f}"),
    ("peak_u", "largest abs(u), 4096 random command sequences of 100 s", "mm/s", "-", "{:.1f}"),
    ("peak_v", "largest abs(v), same sequences", "mm/s", "-", "{:.1f}"),
    ("peak_r", "largest abs(r), same sequences", "rad/s", "-", "{:.3f}"),
)


def table(results: dict[str, float]) -> str:
    """The measured figures as a markdown table."""
    lines = ["| quantity | measured | unit | estimated |", "|---|---|---|---|"]
    for key, name, unit, ref, fmt in ROWS:
        lines.append(f"| {name} | {fmt.format(results[key])} | {unit} | {ref} |")
    return "\n".join(lines)


def main() -> None:
    # One intra-op thread: the tensors are tiny, and MKL's threaded sin/cos/exp stall under
    # CPU contention on small machines (see tests/conftest.py).
    torch.set_num_threads(1)
    cfg = SimConfig()
    print(f"Default `SimConfig` (physics_dt = {cfg.physics_dt} s, float64), "
          "vehicle from rest at heading 0:\n")
    print(table(measure(cfg)))


if __name__ == "__main__":
    main()
