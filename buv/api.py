"""Training from Python with the config the command line uses: ``buv.compose_config`` and
``buv.train_policy``.

    cfg = buv.compose_config(["algo=td3", "seed=1"])   # = buv-train algo=td3 seed=1, as a TrainConfig
    cfg.total_frames = 50_000                           # a dataclass: change it in Python
    policy = buv.train_policy(cfg, "runs/td3-s1")      # trains, then returns buv.load_policy(run dir)
    policy = buv.train_policy(["experiment=method4"], "runs/m4")   # or the overrides themselves

``compose_config`` composes ``buv/conf/config.yaml`` with Hydra's compose API, as ``buv-train`` does
(the presets, ``experiment=...``, the tuned defaults), and types and checks it with
``buv.config.load_config``; a wrong key or value raises ``ConfigError`` before anything runs.
``train_policy`` runs what ``buv-train`` runs (``buv.train.run``: the run dir's lock, a refused
dir that already holds a run) and writes ``.hydra/config.yaml`` once the run starts, so that
``buv-eval`` and ``buv-report`` take the run like one of the command line's. Given overrides, it
also writes ``.hydra/overrides.yaml``, so that ``buv-train resume=<run dir>`` continues the run;
a ``TrainConfig`` changed in Python has no overrides to write (``buv-report`` then groups such
runs by the config keys that differ between them).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from buv.config import ConfigError, TrainConfig, load_config, to_container

__all__ = ["compose_config", "train_policy"]


def compose_config(overrides: Sequence[str] = ()) -> TrainConfig:
    """The ``TrainConfig`` that ``buv-train <overrides>`` runs with (``hydra.*`` keys aside)."""
    from hydra import compose, initialize_config_module

    from buv.conf import CONFIG_MODULE

    if isinstance(overrides, str):
        raise ConfigError(f"overrides={overrides!r} is not allowed: overrides must be a list of "
                          "strings, e.g. ['algo=td3', 'seed=1']")
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3", job_name="buv"):
        composed = compose(config_name="config", overrides=list(overrides))
    return load_config(composed)


def train_policy(config: TrainConfig | Sequence[str] | Mapping, run_dir: str | os.PathLike):
    """Train into ``run_dir`` and return its policy (``buv.load_policy``: ``best.pt``, else
    ``last.pt``), with the last evaluation's figures in ``policy.info["final_eval"]``.

    ``config``: a ``TrainConfig`` (``compose_config``'s, changed or not), the command line's
    overrides (a list of strings, composed by ``compose_config``), or a mapping for
    ``buv.config.load_config`` (the schema's defaults, not ``buv/conf/config.yaml``'s)."""
    from buv.load import load_policy
    from buv.train import run

    overrides: list[str] = []
    if isinstance(config, TrainConfig):
        cfg = load_config(config)  # validated, as a composed one is
    elif isinstance(config, Mapping):
        cfg = load_config(config)
    elif isinstance(config, Sequence) and not isinstance(config, str):
        overrides = [str(o) for o in config]
        cfg = compose_config(overrides)
    else:
        raise ConfigError(f"config={config!r} is not allowed: config must be a TrainConfig, a "
                          "list of overrides (['algo=td3']) or a mapping")
    if cfg.resume:
        raise ConfigError(f"resume={cfg.resume!r} is not allowed in train_policy: continue a run "
                          "with buv-train resume=<run dir>")
    if not cfg.checkpoint.enabled:
        raise ConfigError("checkpoint.enabled=False is not allowed in train_policy: it returns the "
                          "policy from the run's checkpoint")
    run_dir = Path(run_dir)
    metrics = run(cfg, run_dir, on_start=lambda: _write_run_files(run_dir, cfg, overrides))
    policy = load_policy(run_dir)
    policy.info["final_eval"] = dict(metrics)
    return policy


def _write_run_files(run_dir: Path, cfg: TrainConfig, overrides: list[str]) -> None:
    """``.hydra/config.yaml`` (the resolved config) and the ``overrides.yaml`` of a CLI run."""
    from omegaconf import OmegaConf

    out = run_dir / ".hydra"
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(to_container(cfg)), encoding="utf-8")
    if overrides:
        (out / "overrides.yaml").write_text(OmegaConf.to_yaml(overrides), encoding="utf-8")
