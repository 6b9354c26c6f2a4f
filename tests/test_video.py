"""``buv.experiments.video``: controllers side by side, one frame per control step until each episode ends,
written as MP4 (imageio-ffmpeg) or, without it, a GIF."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
import torch
from conftest import ok, run_m, tiny_run_overrides

import buv
from buv.envs.factory import env_config
from buv.experiments.video import condition_video, side_by_side


def trajectories(max_steps: int, steps: int = 8):
    """[2, steps] trajectories as the evaluation keeps them (state after each step, ``alive``)."""
    cfg = env_config(None, task={"max_steps": max_steps})
    env = buv.make_env(2, cfg=cfg, seed=0)
    turn = torch.tensor([[1.0, -1.0], [1.0, -1.0]])
    td = env.rollout(steps, lambda td: td.set("action", turn), break_when_any_done=False)
    nxt = td["next"]
    done = nxt["done"]
    ended = done.long().cummax(1).values.bool()  # the env restarts a vehicle: not in a trajectory
    nxt.set("alive", torch.cat((torch.ones_like(done[:, :1]), ~ended[:, :-1]), 1))
    return cfg, nxt


def read_frames(path):
    import imageio.v3 as iio

    return iio.imread(path, index=None)


def test_mp4_puts_the_controllers_side_by_side_until_the_longer_episode_ends(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    cfg, long = trajectories(max_steps=8)
    _, short = trajectories(max_steps=5)
    path = condition_video({"policy": long, "PID": short}, cfg, tmp_path / "video_static")
    assert path.name == "video_static.mp4"
    frames = read_frames(path)
    assert frames.shape == (8, 400, 2 * 400 + 4, 3)  # the longer episode: 8 control steps
    left, right = frames[:, :, :400].astype(int), frames[:, :, 404:].astype(int)
    assert np.abs(left[1] - left[0]).mean() > 0.1  # the left vehicle moves
    assert np.abs(right[7] - right[4]).mean() < 2.0  # the right one's episode ended at step 5


def test_without_ffmpeg_a_gif_is_written(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    cfg, traj = trajectories(max_steps=4, steps=4)
    path = condition_video({"policy": traj}, cfg, tmp_path / "video")
    from PIL import Image

    assert path.suffix == ".gif" and Image.open(path).n_frames == 4


def test_side_by_side_holds_the_last_frame_of_a_shorter_panel():
    a = [np.full((2, 2, 3), i, np.uint8) for i in range(3)]
    b = [np.full((2, 2, 3), 100, np.uint8)]
    out = side_by_side([a, b])
    assert len(out) == 3 and out[2].shape == (2, 8, 3)
    assert (out[2][:, :2] == 2).all() and (out[2][:, 6:] == 100).all() and (out[2][:, 2:6] == 255).all()


def test_buv_eval_video_writes_one_mp4_per_scenario_policy_and_pid_side_by_side(trained_run,
                                                                                tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    run = trained_run(*tiny_run_overrides("ddpg", "none"))  # an end-to-end test's run, shared
    ok(run_m("buv.eval", f"checkpoint={run}", "controller=both", "scenarios=[static,line]",
             "video=true", "plots=false", "episodes=1", "max_steps=12", "test_starts=0",
             f"hydra.run.dir={tmp_path / 'eval'}", timeout=600))
    videos = sorted((tmp_path / "eval").glob("video_*.mp4"))
    assert [v.name for v in videos] == ["video_line.mp4", "video_static.mp4"]
    for v in videos:
        frames = read_frames(v)
        assert frames.shape[1:] == (400, 2 * 400 + 4, 3) and 1 <= frames.shape[0] <= 12
    summary = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert sorted(summary["videos"]) == ["video_line.mp4", "video_static.mp4"]
