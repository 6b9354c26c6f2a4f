"""Evaluation experiments: named scenarios, the controllers compared (the PID, trained checkpoints)
and the paper-style plots used by ``python -m buv.eval`` (its config: ``eval_config``, torch-free;
its run: ``eval_run``). The rollout and the metrics are ``buv.evaluation``'s; ``buv.report``
aggregates training sweeps. Evaluation-only studies over a grid of conditions (``studies``; ``python -m buv.experiments.table3`` / ``.gompertz``) and a
sweep's raw results (``python -m buv.experiments.results``) are modules of their own."""

from buv.lazy import lazy_names

_LAZY = {**{name: "buv.experiments.controllers" for name in (
    "Controller", "load_checkpoint_controller", "pid_controller")},
    **{name: "buv.experiments.checkpoint_args" for name in (
        "CheckpointLoadError", "expand_checkpoints")},
    **{name: "buv.experiments.scenarios" for name in (
        "SCENARIOS", "Scenario", "ScenarioError", "condition_name", "get_scenario",
        "resolve_scenarios")}}
# the controllers pull in torch and the envs: imported on first use, so that python -m
# buv.eval reads its config (buv.experiments.eval_config) without them
__getattr__ = lazy_names(__name__, _LAZY)

__all__ = [
    "CheckpointLoadError", "Controller", "SCENARIOS", "Scenario", "ScenarioError",
    "condition_name", "expand_checkpoints", "get_scenario", "load_checkpoint_controller",
    "pid_controller", "resolve_scenarios",
]
