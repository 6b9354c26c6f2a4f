"""The Hydra configuration of ``buv-train`` (``config.yaml``, its groups and the paper's presets)
and ``buv-eval`` (``eval.yaml``, ``eval/``), shipped inside the package so that an installed wheel
trains from any directory: the commands name it ``pkg://buv.conf``, and code that composes it
outside a command uses ``hydra.initialize_config_module(CONFIG_MODULE)``. The schema that types
every key is ``buv.config``; ``buv.eval.EvalRunConfig`` for the evaluation."""

CONFIG_MODULE = "buv.conf"

from pathlib import Path  # noqa: E402

CONF_DIR = Path(__file__).resolve().parent  # its YAML files, for code that reads one as data
