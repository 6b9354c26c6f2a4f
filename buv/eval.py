"""``python -m buv.eval``: evaluate a trained checkpoint, the PID supervisor, or both side by side,
on named scenarios (``buv.experiments.scenarios``), with the Gompertz shaping off, on or both.

    python -m buv.eval                                         # PID on the static scenario (~15 s)
    python -m buv.eval checkpoint=runs/2025-01-01/12-00-00     # that run's best.pt and the PID
    python -m buv.eval checkpoint=runs/.../checkpoints/last.pt controller=checkpoint
    python -m buv.eval scenarios=all gompertz=both episodes=8
    python -m buv.eval scenarios=[state_disturbance,control_disturbance] checkpoint=...
    python -m buv.eval eval=table3 checkpoint=...              # a preset of buv/conf/eval/
    python -m buv.eval checkpoint=... test_starts=256 seed=1   # a bigger test set, other draws

Every condition runs each controller on two start sets (``buv.evaluation``): the scenario's fixed
starts (the paper's four for ``static``) and a held-out test set of ``test_starts`` (64) random
starts inside the camera's view, drawn from the evaluation seed's ``test`` stream -- never the
validation set that chose ``best.pt`` during training. Success rates come with a 95% Wilson
interval; control steps average the reached episodes only, beside "reached k of n".

Writes into its run dir (``runs/eval/<date>/<time>`` unless ``hydra.run.dir=...``):
``metrics.json`` (per condition, start set and controller: the aggregate metrics, and a per-start
table for the fixed starts), ``episodes.csv`` (one row per episode), ``summary.md`` (the metrics
table) and the PNG plots of the fixed-start episodes (``fig07_paths_static.png``,
``fig12_body_static.png``, ...). Metric definitions: ``buv.evaluation`` and
``docs/experiments.md``. Runs on CPU, offline.
"""

from __future__ import annotations

import logging
import sys

from buv.experiments.checkpoint_args import CheckpointLoadError
from buv.experiments.eval_config import (
    CONTROLLERS,
    EvalError,
    EvalRunConfig,
    load_eval_config,
)
from buv.lazy import lazy_names
from buv.validation import ConfigError

log = logging.getLogger("buv.eval")

# the run itself, imported on first use (it pulls in torch and the experiments)
_LAZY = {name: "buv.experiments.eval_run" for name in (
    "SETS", "TABLE_COLUMNS", "build_controllers", "evaluate", "markdown_table")}
__getattr__ = lazy_names(__name__, _LAZY)

__all__ = ["CONTROLLERS", "EvalError", "EvalRunConfig", "load_eval_config", *_LAZY]


def _register() -> None:
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="eval_schema", node=EvalRunConfig)


def _hydra_main():
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import DictConfig

    _register()

    @hydra.main(version_base="1.3", config_path="pkg://buv.conf", config_name="eval")
    def main(cfg: DictConfig) -> None:
        from buv.experiments.scenarios import ScenarioError

        try:
            run_cfg = load_eval_config(cfg)
            run_cfg.validate()  # a bad value, scenario name or path is refused before torch
            run_cfg.scenario_list()
            run_cfg.checkpoint_paths()
        except (ConfigError, ScenarioError, CheckpointLoadError) as err:
            _refuse(err)
        # the config is valid: torch and the experiments from here on, torch's threads first
        import torch

        from buv.experiments.eval_run import evaluate

        torch.set_num_threads(int(cfg.get("num_threads", 1)))
        try:
            evaluate(run_cfg, HydraConfig.get().runtime.output_dir)
        except (ConfigError, ScenarioError, CheckpointLoadError) as err:
            _refuse(err)

    return main


def _refuse(err: Exception):
    log.error("eval error: %s", err)
    raise SystemExit(f"eval error: {err}") from None


if __name__ == "__main__":
    sys.argv = list(sys.argv)
    _hydra_main()()
