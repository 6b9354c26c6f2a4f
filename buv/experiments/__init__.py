"""Evaluation experiments: named scenarios, the controllers compared (the PID, trained checkpoints)
and the paper-style plots used by ``python -m buv.eval``. The rollout and the metrics are
``buv.evaluation``'s; ``buv.report`` aggregates training sweeps. Evaluation-only studies over a
grid of conditions (``studies``; ``python -m buv.experiments.table3`` / ``.gompertz``) and a
sweep's raw results (``python -m buv.experiments.results``) are modules of their own."""

from buv.experiments.controllers import (
    CheckpointLoadError,
    Controller,
    expand_checkpoints,
    load_checkpoint_controller,
    pid_controller,
)
from buv.experiments.scenarios import (
    SCENARIOS,
    Scenario,
    ScenarioError,
    condition_name,
    get_scenario,
    resolve_scenarios,
)

__all__ = [
    "CheckpointLoadError", "Controller", "SCENARIOS", "Scenario", "ScenarioError",
    "condition_name", "expand_checkpoints", "get_scenario", "load_checkpoint_controller",
    "pid_controller", "resolve_scenarios",
]
