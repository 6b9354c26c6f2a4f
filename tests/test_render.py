"""``buv/Tracking-v0`` renders: the picture shows the vehicle, fins, camera wedge, target and
tolerance circle where the state says they are; gymnasium's checker and RecordVideo accept it;
human mode draws into a matplotlib window."""

from __future__ import annotations

import importlib.util
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import buv  # noqa: F401  (registers buv/Tracking-v0)
from buv.envs.render import HULL_RGB, TARGET_RGB, TOL_IN, TOL_OUT, WATER, Scene, render_scene

SIZE, EXTENT = 400, 2.0
PPM = SIZE / EXTENT
CAMERA = (0.1, 1.5, math.radians(50))


def scene(**kw) -> Scene:
    base = dict(pose=(0.0, 0.0, 0.0), target=(0.8, 0.3), fin_frequency=(0.5, -0.5),
                workspace_center=(0.4, 0.0), tolerance=0.015, in_tolerance=False, camera=CAMERA)
    return Scene(**{**base, **kw})


def pixel(frame: np.ndarray, col: float, row: float) -> tuple[int, ...]:
    return tuple(int(v) for v in frame[round(row), round(col)])


def test_picture_puts_target_hull_and_wedge_where_the_state_says():
    frame = render_scene(scene(), SIZE, EXTENT)
    assert frame.shape == (SIZE, SIZE, 3) and frame.dtype == np.uint8
    # the view is centred on P_c, 0.4 m ahead of the vehicle heading north (up)
    centre = SIZE / 2
    assert pixel(frame, centre + 0.3 * PPM, centre - 0.4 * PPM) == TARGET_RGB  # target (0.8, 0.3)
    assert pixel(frame, centre, centre + 0.4 * PPM) == HULL_RGB  # the vehicle at the origin
    inside = pixel(frame, centre - 0.3 * PPM, centre - 0.5 * PPM)  # in the wedge, off the grid
    outside = pixel(frame, centre - 0.7 * PPM, centre + 0.55 * PPM)  # behind the vehicle
    assert inside != WATER and outside == WATER


def test_heading_turns_the_picture_and_the_tolerance_circle_shows_the_d_flag():
    east = render_scene(scene(pose=(0.0, 0.0, math.pi / 2), target=(0.0, 0.4)), SIZE, EXTENT)
    centre = SIZE / 2  # heading east: P_c is 0.4 m to the right of the vehicle
    assert pixel(east, centre - 0.4 * PPM, centre) == HULL_RGB
    r = 0.015 * PPM
    for flag, colour in ((False, TOL_OUT), (True, TOL_IN)):
        frame = render_scene(scene(in_tolerance=flag, target=(5.0, 5.0)), SIZE, EXTENT)
        ring = {pixel(frame, centre + dx, centre) for dx in np.arange(r - 1, max(r, 3.0) + 1, 0.5)}
        assert colour in ring


def test_fins_show_their_frequency_and_sign():
    def fin_pixels(f1, f2):
        frame = render_scene(scene(fin_frequency=(f1, f2), target=(5.0, 5.0)), SIZE, EXTENT)
        centre, side = SIZE / 2, (0.07 + 0.0175) * PPM  # the fins' centre lines, port and starboard
        return pixel(frame, centre - side, centre + 0.4 * PPM), pixel(frame, centre + side, centre + 0.4 * PPM)
    port, starboard = fin_pixels(1.0, -1.0)
    assert port == (255, 0, 0) and starboard == (0, 0, 255)  # forward red, reverse blue
    assert fin_pixels(0.0, 0.0) == ((255, 255, 255), (255, 255, 255))


@pytest.mark.filterwarnings("ignore:.*Box observation space.*:UserWarning",
                            "ignore:.*render_mode='ansi'.*:UserWarning")
def test_rgb_array_env_passes_the_render_checks_and_frames_follow_the_state():
    env = gym.make("buv/Tracking-v0", render_mode="rgb_array")
    check_env(env.unwrapped)  # includes gymnasium's render checks
    env.reset(seed=0)
    first = env.render()
    for _ in range(8):
        env.step(np.array([1.0, -1.0], dtype=np.float32))
    later = env.render()
    assert first.shape == later.shape == (400, 400, 3) and not np.array_equal(first, later)
    assert env.metadata["render_fps"] == pytest.approx(4.0)  # 1 / control_dt
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("buv/Tracking-v0", render_mode="ansi")


@pytest.mark.skipif(importlib.util.find_spec("moviepy") is None,
                    reason="RecordVideo needs moviepy (the [video] extra)")
def test_gymnasium_record_video_writes_an_mp4(tmp_path):
    env = gym.wrappers.RecordVideo(gym.make("buv/Tracking-v0", render_mode="rgb_array",
                                            task={"max_steps": 12}), str(tmp_path),
                                   episode_trigger=lambda ep: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    assert video.stat().st_size > 1000


def test_human_mode_draws_each_step_into_a_window():
    import matplotlib.pyplot as plt

    plt.switch_backend("Agg")  # no display in tests: the window is drawn off-screen
    env = gym.make("buv/Tracking-v0", render_mode="human").unwrapped
    env.reset(seed=0)
    fig, image = env._window
    before = image.get_array().copy()
    env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert not np.array_equal(image.get_array(), before)
    env.close()
    assert not plt.fignum_exists(fig.number)
