"""A top-down picture of one vehicle and its target, for ``render()`` and videos.

Seen from above in the world frame (Fossen: x north = up, y east = right), centred a little ahead
of the vehicle (on P_c, where the target should be):
the hull and its two fins (length and colour from the fins' actual frequencies: red forward
thrust, blue reverse), the camera's view wedge (min to max range, +-half angle), the target, and
the tolerance circle of eq. 2 around the workspace centre P_c (green while the target is inside).
A grid every 0.25 m fixed to the world shows the vehicle's own motion. Drawn with Pillow's
rasteriser: about a millisecond a frame, fast enough for video.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from buv.sim.frames import body_to_world

# Drawing sizes [m] (the picture's, not the model's: the dynamics have no hull shape).
HULL_LENGTH, HULL_WIDTH = 0.32, 0.14
FIN_LENGTH, FIN_WIDTH = 0.22, 0.035
GRID = 0.25
WATER, GRID_RGB, HULL_RGB = (206, 228, 240), (186, 210, 226), (70, 80, 96)
WEDGE_RGBA, TARGET_RGB = (255, 214, 90, 90), (214, 40, 40)
TOL_OUT, TOL_IN = (40, 40, 40), (20, 160, 60)


@dataclass
class Scene:
    """What one picture shows; positions in the world frame [m], angles [rad]."""

    pose: tuple[float, float, float]  # vehicle x, y, psi
    target: tuple[float, float]  # target x, y
    fin_frequency: tuple[float, float]  # fin 1 (left), fin 2 (right), in [-1, 1]
    workspace_center: tuple[float, float]  # P_c in the body frame [m]
    tolerance: float  # eq. 2's epsilon [m]
    in_tolerance: bool
    camera: tuple[float, float, float]  # min range [m], max range [m], half angle [rad]
    label: str = ""


def render_scene(scene: Scene, size: int = 400, extent: float = 2.0) -> np.ndarray:
    """``size`` x ``size`` RGB uint8 array of ``scene``, ``extent`` metres across."""
    ppm = size / extent  # pixels per metre
    xv, yv, psi = scene.pose
    dx0, dy0 = body_to_world(*scene.workspace_center, psi)
    x0, y0 = xv + dx0, yv + dy0  # the view's centre

    def px(x: float, y: float) -> tuple[float, float]:  # world -> pixel (col, row)
        return (size / 2 + (y - y0) * ppm, size / 2 - (x - x0) * ppm)

    def body(bx: float, by: float) -> tuple[float, float]:  # body -> pixel
        dx, dy = body_to_world(bx, by, psi)
        return px(xv + dx, yv + dy)

    img = Image.new("RGB", (size, size), WATER)
    draw = ImageDraw.Draw(img, "RGBA")
    half = extent / 2
    for k in range(math.floor((x0 - half) / GRID), math.ceil((x0 + half) / GRID) + 1):
        draw.line([px(k * GRID, y0 - half), px(k * GRID, y0 + half)], fill=GRID_RGB)
    for k in range(math.floor((y0 - half) / GRID), math.ceil((y0 + half) / GRID) + 1):
        draw.line([px(x0 - half, k * GRID), px(x0 + half, k * GRID)], fill=GRID_RGB)

    r_min, r_max, half_angle = scene.camera
    arc = np.linspace(-half_angle, half_angle, 25)
    wedge = [body(r_max * math.cos(a), r_max * math.sin(a)) for a in arc]
    wedge += [body(r_min * math.cos(a), r_min * math.sin(a)) for a in arc[::-1]]
    draw.polygon(wedge, fill=WEDGE_RGBA)

    for side, f in ((-1.0, scene.fin_frequency[0]), (1.0, scene.fin_frequency[1])):  # port, starboard
        length = FIN_LENGTH * (0.35 + 0.65 * min(abs(f), 1.0))
        by = side * (HULL_WIDTH / 2 + FIN_WIDTH / 2)
        corners = [(length / 2, by - FIN_WIDTH / 2), (length / 2, by + FIN_WIDTH / 2),
                   (-length / 2, by + FIN_WIDTH / 2), (-length / 2, by - FIN_WIDTH / 2)]
        level = int(255 * min(abs(f), 1.0))
        colour = (255, 255 - level, 255 - level) if f >= 0 else (255 - level, 255 - level, 255)
        draw.polygon([body(*p) for p in corners], fill=colour, outline=HULL_RGB)
    hull = [(HULL_LENGTH / 2, 0.0), (HULL_LENGTH / 4, HULL_WIDTH / 2),
            (-HULL_LENGTH / 2, HULL_WIDTH / 2), (-HULL_LENGTH / 2, -HULL_WIDTH / 2),
            (HULL_LENGTH / 4, -HULL_WIDTH / 2)]
    draw.polygon([body(*p) for p in hull], fill=HULL_RGB)

    cx, cy = body(*scene.workspace_center)
    r = max(scene.tolerance * ppm, 3.0)
    draw.ellipse([cx - r, cy - r, cx + r, cy + r],
                 outline=TOL_IN if scene.in_tolerance else TOL_OUT, width=2)
    tx, ty = px(*scene.target)
    draw.ellipse([tx - 5, ty - 5, tx + 5, ty + 5], fill=TARGET_RGB)
    if scene.label:
        draw.text((6, 6), scene.label, fill=(0, 0, 0))
    return np.asarray(img)


def scene_of(td, env_config, i: int = 0, label: str = "") -> Scene:
    """The ``Scene`` of vehicle ``i`` of a BUV env's tensordict (its raw keys) and ``EnvConfig``."""
    task, cam = env_config.task, env_config.sim.camera
    return Scene(pose=tuple(td.get("vehicle_pose")[i].tolist()),
                 target=tuple(td.get("target_world")[i].tolist()),
                 fin_frequency=tuple(td.get("fin_frequency")[i].tolist()),
                 workspace_center=task.workspace_center,
                 tolerance=task.tolerance,
                 in_tolerance=bool(td.get("in_tolerance")[i].item()),
                 camera=(cam.min_range, cam.max_range, math.radians(cam.half_angle_deg)),
                 label=label)
