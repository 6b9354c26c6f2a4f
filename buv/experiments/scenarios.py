"""Named evaluation scenarios: each is data -- env overrides, starts, episode length -- in a registry.

A scenario says *what the vehicle faces* (target motion, disturbances, plant perturbation, start
positions, episode length); the base env config (the training run's, or the defaults) says
everything else (plant, camera, reward weights, observation). A scenario's overrides are complete
for the knobs it owns: every key of the target's motion and of the three disturbances starts from
its default and then takes the scenario's value, so a checkpoint trained under, say, pushes or a
mixture of target motions is evaluated on ``static`` without them, and on ``line`` at the
scenario's speed, not its training distribution's.

Gompertz shaping (eq. 21) is a separate axis: ``condition(scenario, gompertz=True)`` runs any
scenario with the deployment shaping on (``<name>-gompertz`` in file names and tables).

    from buv.experiments import SCENARIOS, get_scenario
    sc = get_scenario("state_disturbance")
    env_cfg = sc.env_config(base_cfg, gompertz=False)   # an EnvConfig with task.start.mode=fixed
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from buv.envs import EnvConfig, env_config
from buv.envs.task import PAPER_STARTS_MM
from buv.sim.params import TargetConfig
from buv.transforms.config import DisturbanceConfig

FAR_STARTS_MM = [[800.0, 200.0], [800.0, -200.0]]  # Table III / Figs. 8-9's starts

# Plot kinds and the paper figure each one's style follows by default.
DEFAULT_FIGURES = {"paths": "fig07", "body": "fig12", "fins": "fig13-14", "reward": "fig15"}



class ScenarioError(ValueError):
    """An unknown scenario name (the message lists the known ones)."""


@dataclass(frozen=True)
class Scenario:
    """One evaluation setting.

    Attributes:
        name: registry key (also used in file names).
        description: one line, with the paper's section/figure it reproduces.
        overrides: dotted ``EnvConfig`` keys -> values, applied on the base env config.
        starts_mm: vehicle start positions (x, y) [mm], target at the world origin; vehicle
            ``i`` of the batch starts at ``starts_mm[i % len(starts_mm)]``.
        heading: start heading [rad] (pi faces the target from the paper's starts).
        max_steps: episode length [control steps].
        repeats: episodes per start by default (stochastic scenarios use several; all run in one
            batched env of ``len(starts_mm) * repeats`` vehicles).
        figures: plot kind -> paper figure label for file names/titles (defaults: ``DEFAULT_FIGURES``).
    """

    name: str
    description: str
    overrides: Mapping[str, Any]
    starts_mm: tuple[tuple[float, float], ...] = tuple(tuple(p) for p in PAPER_STARTS_MM)
    heading: float = 3.141592653589793
    max_steps: int = 200
    repeats: int = 1
    figures: Mapping[str, str] = field(default_factory=dict)

    def figure(self, kind: str) -> str:
        return self.figures.get(kind, DEFAULT_FIGURES[kind])

    def env_overrides(self, gompertz: bool = False, max_steps: int | None = None) -> dict[str, Any]:
        """All dotted overrides this scenario applies (start mode fixed, its starts, shaping)."""
        return {
            **_OWNED_DEFAULTS,
            "sim.randomization.enabled": False,
            **dict(self.overrides),
            "task.start.mode": "fixed",
            "task.start.fixed_mm": [list(p) for p in self.starts_mm],
            "task.start.heading": float(self.heading),
            "task.max_steps": int(max_steps or self.max_steps),
            "shaping.gompertz": bool(gompertz),
        }

    def env_config(self, base: EnvConfig | Mapping | None = None, gompertz: bool = False,
                   max_steps: int | None = None, extra: Mapping[str, Any] | None = None) -> EnvConfig:
        """``base`` with this scenario's overrides, then ``extra`` (dotted or nested keys)."""
        cfg = env_config(base, **self.env_overrides(gompertz, max_steps))
        if extra:
            cfg = env_config(cfg, **flatten_overrides(extra))
        return cfg


def flatten_overrides(overrides: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested and/or dotted overrides -> one flat dict of dotted keys (so that ``{"task": {"a": 1},
    "task.b": 2}`` sets both keys instead of one replacing the other)."""
    out: dict[str, Any] = {}
    for k, v in overrides.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_overrides(v, key + "."))
        else:
            out[key] = v
    return out


# Every key a scenario owns, at its default (no disturbance, a static target's settings).
_OWNED_DEFAULTS = {**flatten_overrides(asdict(TargetConfig()), "task.target."),
                   **flatten_overrides(asdict(DisturbanceConfig()), "disturbance.")}


def _sc(name: str, description: str, overrides: Mapping[str, Any], **kw) -> Scenario:
    return Scenario(name=name, description=description, overrides=dict(overrides), **kw)


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    _sc("static", "Sec. VII-A / Fig. 7 / Table II: static target at the origin, the paper's four "
        "starts", {"task.target.kind": "static"},
        figures={"paths": "fig07", "body": "fig12", "fins": "fig13-14", "reward": "fig15"}),
    _sc("line", "Sec. VII-B: target moving along a straight line (0.03 m/s, random direction)",
        {"task.target.kind": "line"}, max_steps=400, repeats=4,
        figures={"body": "fig18", "fins": "fig19", "reward": "fig20"}),
    _sc("random_walk", "Sec. VII-B: randomly moving target (Ornstein-Uhlenbeck velocity)",
        {"task.target.kind": "random_walk"}, max_steps=400, repeats=4,
        figures={"body": "fig21", "fins": "fig19", "reward": "fig20"}),
    _sc("push", "Sec. VII-C: random pushes on the body (force/moment impulses), static target",
        {"task.target.kind": "static", "disturbance.push.enabled": True}, repeats=4,
        figures={"body": "fig22", "reward": "fig23"}),
    _sc("push_line", "Sec. VII-C / Figs. 22-23: pushes while tracking a target on a line",
        {"task.target.kind": "line", "disturbance.push.enabled": True}, max_steps=400, repeats=4,
        figures={"body": "fig22", "reward": "fig23"}),
    _sc("state_disturbance", "Table III / Fig. 8: Gaussian noise (50 mm std) on the observed "
        "target position at random moments, starts (800, +-200) mm",
        {"task.target.kind": "static", "disturbance.state.enabled": True,
         "disturbance.state.std_mm": 50.0},
        starts_mm=tuple(tuple(p) for p in FAR_STARTS_MM), repeats=4, figures={"paths": "fig08"}),
    _sc("control_disturbance", "Table III / Fig. 9: Gaussian noise (std 0.5) on the executed fin "
        "frequencies at random moments, starts (800, +-200) mm",
        {"task.target.kind": "static", "disturbance.control.enabled": True,
         "disturbance.control.std": 0.5},
        starts_mm=tuple(tuple(p) for p in FAR_STARTS_MM), repeats=4, figures={"paths": "fig09"}),
    _sc("perturbed", "Perturbed vehicle parameters (per-episode domain randomisation, "
        "sim.randomization.enabled=true), static target", {
            "task.target.kind": "static", "sim.randomization.enabled": True}, repeats=4),
)}


def get_scenario(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ScenarioError(f"unknown scenario {name!r}; known scenarios: "
                            f"{', '.join(SCENARIOS)} (or 'all')") from None


def resolve_scenarios(names: str | Iterable[str]) -> list[Scenario]:
    """``"all"``, one name, a comma-separated string or a list -> scenarios (unknown names fail,
    listing the known ones)."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    names = list(names)
    if not names:
        raise ScenarioError(f"no scenario given; known scenarios: {', '.join(SCENARIOS)} (or 'all')")
    if "all" in names:
        return list(SCENARIOS.values())
    return [get_scenario(str(n)) for n in dict.fromkeys(names)]


def condition_name(scenario: Scenario | str, gompertz: bool) -> str:
    """``static`` / ``static-gompertz``: the key of one (scenario, shaping) pair."""
    name = scenario if isinstance(scenario, str) else scenario.name
    return f"{name}-gompertz" if gompertz else name


__all__ = ["DEFAULT_FIGURES", "FAR_STARTS_MM", "SCENARIOS",
           "Scenario", "ScenarioError", "condition_name", "flatten_overrides", "get_scenario", "resolve_scenarios"]
