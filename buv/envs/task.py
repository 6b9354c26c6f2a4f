"""The tracking task: where episodes start, what counts as success and when they end."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from buv.sim.params import _require
from buv.sim.target import TargetConfig

START_MODES = ("random", "fixed")

PAPER_STARTS_MM = [[300.0, 200.0], [300.0, -200.0], [800.0, 200.0], [800.0, -200.0]]


@dataclass
class StartConfig:
    """Vehicle start states; the target starts at the world origin.

    ``fixed`` cycles over ``fixed_mm`` (the paper's four starts by default): vehicle i of the
    batch starts at ``fixed_mm[i % len(fixed_mm)]``. ``random`` draws x, y uniformly in the
    ranges and the heading in ``heading +- heading_jitter``, redrawing any start whose target
    would be out of the camera's view.
    """

    mode: str = "random"  # random | fixed
    fixed_mm: list[list[float]] = field(default_factory=lambda: [list(p) for p in PAPER_STARTS_MM])  # [mm] vehicle (x, y)
    heading: float = math.pi  # [rad] start heading; pi faces the target from the paper's starts
    heading_jitter: float = 0.3  # [rad] random mode: uniform +- spread around heading
    x_min: float = 0.2  # [m] random mode: vehicle x range
    x_max: float = 1.0  # [m]
    y_min: float = -0.3  # [m] random mode: vehicle y range
    y_max: float = 0.3  # [m]

    def validate(self) -> None:
        _require(self.mode in START_MODES, "task.start.mode", self.mode, f"one of {START_MODES}")
        _require(len(self.fixed_mm) > 0 and all(len(p) == 2 for p in self.fixed_mm),
                 "task.start.fixed_mm", self.fixed_mm, "a non-empty list of [x, y] pairs in mm")
        _require(self.x_min <= self.x_max, "task.start.x_min", self.x_min, f"<= x_max={self.x_max}")
        _require(self.y_min <= self.y_max, "task.start.y_min", self.y_min, f"<= y_max={self.y_max}")
        _require(self.heading_jitter >= 0, "task.start.heading_jitter", self.heading_jitter, ">= 0")


@dataclass
class TaskConfig:
    """Success region, episode limits and target motion."""

    target: TargetConfig = field(default_factory=TargetConfig)
    start: StartConfig = field(default_factory=StartConfig)
    workspace_center_mm: list[float] = field(default_factory=lambda: [400.0, 0.0])  # P_c [mm], body frame
    tolerance_mm: float = 15.0  # epsilon of eq. 2 [mm]: the paper's 1.5 cm
    max_steps: int = 200  # control steps before truncation
    lost_time: float = 2.0  # [s] target out of view longer than this terminates the episode

    def validate(self) -> None:
        self.target.validate()
        self.start.validate()
        _require(len(self.workspace_center_mm) == 2, "task.workspace_center_mm",
                 self.workspace_center_mm, "[x, y] in mm")
        _require(self.tolerance_mm > 0, "task.tolerance_mm", self.tolerance_mm, "> 0 [mm]")
        _require(isinstance(self.max_steps, int) and self.max_steps > 0, "task.max_steps",
                 self.max_steps, "an int >= 1")
        _require(self.lost_time >= 0, "task.lost_time", self.lost_time, ">= 0 [s]")
