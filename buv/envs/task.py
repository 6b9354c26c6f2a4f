"""The tracking task: where episodes start, what counts as success and when they end."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from buv.sim.params import CameraConfig, TargetConfig
from buv.validation import ConfigError, check, choice, integer, join, number, positive

if TYPE_CHECKING:  # the configs are read without torch (buv.config); the checks compute with it
    import torch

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

    def validate(self, prefix: str = "task.start") -> None:
        choice(join(prefix, "mode"), self.mode, START_MODES)
        check(join(prefix, "fixed_mm"), self.fixed_mm, len(self.fixed_mm) > 0 and all(
            len(p) == 2 and all(math.isfinite(c) for c in p) for p in self.fixed_mm),
              "a non-empty list of finite [x, y] pairs in mm")
        number(join(prefix, "heading"), self.heading, unit="[rad]")
        number(join(prefix, "heading_jitter"), self.heading_jitter, lo=0, unit="[rad]")
        for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
            number(join(prefix, hi), getattr(self, hi), unit="[m]")
            number(join(prefix, lo), getattr(self, lo), hi=getattr(self, hi),
                   unit=f"[m] ({hi} bounds it)")


@dataclass
class TaskConfig:
    """Success region, episode limits and target motion."""

    target: TargetConfig = field(default_factory=TargetConfig)
    start: StartConfig = field(default_factory=StartConfig)
    workspace_center_mm: list[float] = field(default_factory=lambda: [400.0, 0.0])  # P_c [mm], body frame
    tolerance_mm: float = 15.0  # epsilon of eq. 2 [mm]: the paper's 1.5 cm
    max_steps: int = 200  # control steps before truncation
    lost_time: float = 2.0  # [s] target out of view longer than this terminates the episode

    def validate(self, prefix: str = "task") -> None:
        self.target.validate(join(prefix, "target"))
        self.start.validate(join(prefix, "start"))
        check(join(prefix, "workspace_center_mm"), self.workspace_center_mm,
              len(self.workspace_center_mm) == 2
              and all(math.isfinite(c) for c in self.workspace_center_mm), "finite [x, y] in mm")
        positive(join(prefix, "tolerance_mm"), self.tolerance_mm, unit="[mm]")
        integer(join(prefix, "max_steps"), self.max_steps, 1)
        number(join(prefix, "lost_time"), self.lost_time, lo=0, unit="[s]")

    @property
    def workspace_center(self) -> tuple[float, float]:
        """P_c = (x_c, y_c) [m] in the body frame (the config holds it in mm)."""
        x, y = self.workspace_center_mm
        return x / 1000.0, y / 1000.0

    @property
    def tolerance(self) -> float:
        """epsilon of eq. 2 [m]."""
        return self.tolerance_mm / 1000.0


def sees_target(x, y, heading, camera: CameraConfig) -> torch.Tensor:
    """Whether a vehicle at world ``(x, y)`` [m] with ``heading`` [rad] sees the target at the
    world origin, where every episode's target starts."""
    import torch

    from buv.sim.camera import in_view
    from buv.sim.frames import world_to_body

    x, y, heading = (torch.as_tensor(v, dtype=torch.float64) for v in (x, y, heading))
    return in_view(torch.stack(world_to_body(-x, -y, heading), -1), camera)


def check_starts_in_view(start: StartConfig, camera: CameraConfig, prefix: str = "task.start") -> None:
    """An episode whose target starts out of the camera's view is lost from its first step (for
    the PID too): refuse fixed starts that cannot see the target, and random-start ranges in
    which no start does (a 41 x 41 x 9 grid over x, y and the heading's spread)."""
    import torch

    view = (f"the camera sees {camera.min_range}-{camera.max_range} m ahead within "
            f"+-{camera.half_angle_deg} deg")
    if start.mode == "fixed":
        xy = torch.tensor(start.fixed_mm, dtype=torch.float64) / 1000.0
        seen = sees_target(xy[:, 0], xy[:, 1], torch.full((len(xy),), start.heading), camera)
        blind = [p for p, ok in zip(start.fixed_mm, seen.tolist(), strict=True) if not ok]
        if blind:
            raise ConfigError(
                f"{join(prefix, 'fixed_mm')}={start.fixed_mm!r} is not allowed: every fixed start "
                f"must see the target at the origin with {join(prefix, 'heading')}="
                f"{start.heading:.3g} rad ({view}); {blind} do{'es' if len(blind) == 1 else ''} "
                "not, so the episode would be lost from its first step")
        return
    grid = torch.linspace(0.0, 1.0, 41, dtype=torch.float64)
    gx, gy, gh = torch.meshgrid(start.x_min + (start.x_max - start.x_min) * grid,
                                start.y_min + (start.y_max - start.y_min) * grid,
                                start.heading + start.heading_jitter * torch.linspace(-1, 1, 9,
                                                                                      dtype=torch.float64),
                                indexing="ij")
    if not bool(sees_target(gx, gy, gh, camera).any()):
        raise ConfigError(
            f"{prefix}: x in [{start.x_min}, {start.x_max}] m, y in [{start.y_min}, "
            f"{start.y_max}] m, heading {start.heading:.3g} +- {start.heading_jitter} rad is not "
            f"allowed: the random starts must include some that see the target at the origin "
            f"({view}); none of these does, so every episode would be lost from its first step")
