"""Evaluation experiments: named scenarios, the controllers compared (the PID, trained checkpoints)
and the paper-style plots used by ``python -m buv.eval``. The rollout and the metrics are
``buv.evaluation``'s; ``buv.report`` aggregates training sweeps."""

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
