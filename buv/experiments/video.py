"""Videos of evaluation episodes: the controllers of one condition side by side (``buv-eval ...
video=true``), one frame per control step, played at the control rate.

Each panel is ``buv.envs.render``'s top-down picture of one episode, labelled with its controller
and time; a panel whose episode has ended holds its last frame. MP4 through imageio's ffmpeg plugin
(imageio-ffmpeg ships its own ffmpeg binary: the ``[video]`` extra); without it, a GIF (Pillow).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from tensordict import TensorDictBase

from buv.envs.render import render_scene, scene_of

log = logging.getLogger(__name__)


def episode_frames(traj: TensorDictBase, env_config, episode: int, label: str) -> list[np.ndarray]:
    """The frames of episode ``episode`` of ``traj`` [N, T] (the state after each step, and
    ``alive``: whether the episode was still running), until its end."""
    one = traj[episode]
    alive = one.get("alive").reshape(-1) if "alive" in one.keys() else None
    steps = int(alive.sum()) if alive is not None else one.batch_size[0]
    dt = env_config.sim.control_dt
    return [render_scene(scene_of(one, env_config, t, f"{label}  t = {(t + 1) * dt:5.2f} s"))
            for t in range(steps)]


def side_by_side(panels: Sequence[list[np.ndarray]]) -> list[np.ndarray]:
    """One frame list from several, left to right; a shorter list holds its last frame."""
    n = max(len(p) for p in panels)
    gap = np.full((panels[0][0].shape[0], 4, 3), 255, dtype=np.uint8)
    frames = []
    for t in range(n):
        row = []
        for p in panels:
            row += [p[min(t, len(p) - 1)], gap]
        frames.append(np.concatenate(row[:-1], axis=1))
    return frames


def write_video(frames: Sequence[np.ndarray], stem: str | Path, fps: float) -> Path:
    """``<stem>.mp4`` (ffmpeg, H.264), or ``<stem>.gif`` where imageio's ffmpeg is missing."""
    stem = Path(stem)
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary)

        path = stem.with_suffix(".mp4")
        with imageio.get_writer(path, fps=fps, codec="libx264", quality=7,
                                macro_block_size=1, ffmpeg_log_level="error") as w:
            for f in frames:
                w.append_data(f)
        return path
    except ImportError:
        from PIL import Image

        log.warning("imageio-ffmpeg is not installed (the [video] extra): writing a GIF")
        path = stem.with_suffix(".gif")
        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0)
        return path


def condition_video(trajs: Mapping[str, TensorDictBase], env_config, stem: str | Path,
                    episode: int = 0) -> Path:
    """One video of episode ``episode`` under each controller of ``trajs`` (label -> [N, T]
    trajectories), side by side in the mapping's order."""
    panels = [episode_frames(traj, env_config, episode, label) for label, traj in trajs.items()]
    return write_video(side_by_side(panels), stem, fps=1.0 / env_config.sim.control_dt)
