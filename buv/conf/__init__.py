"""The Hydra configuration of ``buv-train`` (``config.yaml``, its groups and the paper's presets)
and ``buv-eval`` (``eval.yaml``, ``eval/``), shipped inside the package so that an installed wheel
trains from any directory: the commands name it ``pkg://buv.conf``, and code that composes it
outside a command uses ``hydra.initialize_config_module(CONFIG_MODULE)``. The schema that types
every key is ``buv.config``; ``buv.eval.EvalRunConfig`` for the evaluation."""

CONFIG_MODULE = "buv.conf"

from pathlib import Path  # noqa: E402

CONF_DIR = Path(__file__).resolve().parent  # its YAML files, for code that reads one as data
HELP_COLUMN = 34  # the help templates' description column (buv/conf/hydra/help/train.yaml)


def algo_options() -> list[str]:
    """The ``algo=`` options (one YAML per registry entry, ``buv/conf/algo/``), ``config.yaml``'s
    default first, then alphabetical: the registry's order, read without importing it."""
    import yaml

    defaults = yaml.safe_load((CONF_DIR / "config.yaml").read_text())["defaults"]
    default = next(d["algo"] for d in defaults if isinstance(d, dict) and "algo" in d)
    names = sorted(p.stem for p in (CONF_DIR / "algo").glob("*.yaml"))
    return [default, *(n for n in names if n != default)]


def algorithms_column() -> str:
    """``buv-train --help``'s algorithm options, padded to the description column (the resolver
    ``buv.algorithms`` of the help template)."""
    return " | ".join(algo_options()).ljust(HELP_COLUMN) + "  "


def help_text(command: str) -> str:
    """``buv-<command> --help`` as Hydra prints it (its template, ``hydra/help/<command>.yaml``,
    resolved, ``$$`` unescaped), without composing the config: ``buv.cli`` answers ``--help``
    with it before torch and the training stack are imported (a second, not ~15)."""
    from string import Template

    from omegaconf import OmegaConf

    OmegaConf.register_new_resolver("buv.algorithms", algorithms_column, replace=True)
    node = OmegaConf.load(CONF_DIR / "hydra" / "help" / f"{command}.yaml")
    text = OmegaConf.to_container(OmegaConf.create({"t": node.template}), resolve=True)["t"]
    return Template(text).safe_substitute()
