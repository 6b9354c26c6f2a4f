"""Logger backends: wandb runs grouped by their sweep, tagged, typed; TensorBoard gets the config
as hyper-parameters and text; ``logger=csv`` writes one CSV (metrics.csv); log lines print above
the tqdm bar, never on its line."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import pytest
from hydra.conf import HydraConf
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import OmegaConf
from tqdm import tqdm

from buv.config import LoggerConfig
from buv.training.logging import MetricsCSV, RunLogger, make_logger

CONFIG = {"seed": 3, "algo": {"name": "ddpg", "gamma": 0.98, "max_grad_norm": None},
          "logger": {"tags": ["a", "b"]}}


@pytest.fixture
def in_a_sweep(tmp_path):
    """What a launcher sets up in a sweep job: Hydra's config, in MULTIRUN mode."""
    hydra = OmegaConf.structured(HydraConf)
    hydra.mode = RunMode.MULTIRUN
    hydra.sweep.dir = str(tmp_path / "multirun" / "2026-12-13" / "10-00-00")
    HydraConfig.instance().set_config(OmegaConf.create({"hydra": hydra}))
    yield "2026-12-13/10-00-00"
    HydraConfig.instance().cfg = None


def test_wandb_run_of_a_sweep_is_grouped_by_the_sweep_tagged_and_typed(tmp_path, in_a_sweep,
                                                                          monkeypatch):
    monkeypatch.setenv("WANDB_MODE", "offline")
    cfg = LoggerConfig(backend="wandb", tags=["ablation", "pid"], progress_bar=False)
    logger = make_logger(cfg, tmp_path, "run-1", CONFIG)
    run = logger.backend.experiment
    try:
        assert (run.group, list(run.tags), run.job_type) == (in_a_sweep, ["ablation", "pid"], "train")
        assert run.config["algo"]["gamma"] == 0.98
    finally:
        logger.close()


def test_wandb_group_given_wins_and_a_single_run_has_none(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_MODE", "offline")
    for group, expect in (("my-study", "my-study"), (None, "")):
        logger = make_logger(LoggerConfig(backend="wandb", group=group, job_type="tune",
                                          progress_bar=False), tmp_path / str(group), "r", CONFIG)
        try:
            assert (logger.backend.experiment.group or "", logger.backend.experiment.job_type) == \
                (expect, "tune")
        finally:
            logger.close()


def test_tensorboard_gets_the_config_as_hparams_and_text(tmp_path):
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
    from tensorboard.plugins.hparams import plugin_data_pb2

    logger = make_logger(LoggerConfig(backend="tensorboard", progress_bar=False), tmp_path, "r",
                         CONFIG)
    logger.log({"eval/success_rate": 0.5}, step=10)
    logger.close()
    (events,) = (tmp_path / "tensorboard").rglob("events.out.tfevents.*")  # one file: one run
    values = {v.tag: v for e in EventFileLoader(str(events)).Load() for v in e.summary.value}
    start = plugin_data_pb2.HParamsPluginData.FromString(
        values["_hparams_/session_start_info"].metadata.plugin_data.content).session_start_info
    assert start.hparams["algo.gamma"].number_value == pytest.approx(0.98)
    assert start.hparams["algo.name"].string_value == "ddpg"
    assert start.hparams["algo.max_grad_norm"].string_value == "None"
    assert "_hparams_/experiment" in values and "config/text_summary" in values
    assert values["eval/success_rate"].tensor.float_val == [0.5]  # the scalars in the same file


def test_csv_logger_writes_one_csv_format_metrics_csv(tmp_path):
    logger = make_logger(LoggerConfig(backend="csv", progress_bar=False), tmp_path, "r", CONFIG)
    logger.log({"eval/success_rate": 0.5}, step=10)
    logger.close()
    assert logger.backend is None
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == ["metrics.csv"]


def message_line(err: str, message: str) -> str:
    (line,) = [line for line in err.split("\n") if message in line]
    return line.split("\r")[-1]  # what is left on screen after the carriage returns


def test_log_lines_print_above_the_bar_not_on_its_line(tmp_path, capsys):
    root = logging.getLogger()
    handler = logging.StreamHandler(sys.stderr)  # the console handler Hydra installs
    root.addHandler(handler)
    old_level = root.level
    root.setLevel(logging.INFO)
    try:
        bar = tqdm(total=100, file=sys.stderr, mininterval=0, ascii=True)
        logger = RunLogger(None, MetricsCSV(tmp_path / "metrics.csv"), bar)
        logger.progress(40)
        logging.getLogger("buv.train").info("eval @ 40 frames")
        logger.close()
        assert message_line(capsys.readouterr().err, "eval @ 40") == "eval @ 40 frames"
        assert handler in root.handlers  # the console handler is back after the bar closed
        # without the redirect, the same line would carry the bar:
        bar = tqdm(total=100, file=sys.stderr, mininterval=0, ascii=True)
        bar.update(40)
        logging.getLogger("buv.train").info("eval @ 41 frames")
        bar.close()
        assert message_line(capsys.readouterr().err, "eval @ 41") != "eval @ 41 frames"
    finally:
        root.removeHandler(handler)
        root.setLevel(old_level)


def test_offline_wandb_run_says_where_it_is_and_how_to_sync_it(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("WANDB_MODE", "offline")
    logger = make_logger(LoggerConfig(backend="wandb", progress_bar=False), tmp_path, "r-1", CONFIG)
    logger.log({"eval/success_rate": 0.5}, step=10)
    with caplog.at_level(logging.INFO):
        logger.close()
    (line,) = [r.getMessage() for r in caplog.records if "wandb sync" in r.getMessage()]
    where = line.rsplit("wandb sync ", 1)[1]
    assert Path(where).parent == tmp_path / "wandb" and Path(where).name.startswith("offline-run-")
    assert Path(where).is_dir() and any(Path(where).glob("*.wandb"))


def test_a_plain_progress_line_when_the_bar_would_not_go_to_a_terminal(tmp_path, caplog, capsys,
                                                                       monkeypatch):
    cfg = LoggerConfig(backend="none")
    logger = make_logger(cfg, tmp_path, "r", total_frames=1000)  # pytest's stderr: not a terminal
    assert logger.bar is None and logger.plain is not None
    with caplog.at_level(logging.INFO):
        logger.progress(500, episode_reward=12.34, success_rate=0.5)  # < 30 s since the start
        logger.progress(1000, episode_reward=20.0, success_rate=0.75)  # the end: always
        logger.close()
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("progress:")]
    assert len(lines) == 1 and lines[0].startswith("progress: 1000/1000 frames (100%), ")
    assert lines[0].endswith("; episode_reward 20, success_rate 0.75")
    assert "\r" not in capsys.readouterr().err
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    on_a_terminal = make_logger(cfg, tmp_path / "tty", "r", total_frames=1000)
    assert on_a_terminal.bar is not None and on_a_terminal.plain is None
    on_a_terminal.close()
    assert make_logger(LoggerConfig(backend="none", progress_bar=False), tmp_path / "off", "r",
                       total_frames=10).plain is None
