"""Evaluation experiments: named scenarios, the batched deterministic rollout and its metrics, and
the paper-style plots used by ``python -m buv.eval`` (``buv.report`` aggregates training sweeps)."""

from buv.experiments.rollout import (
    CheckpointLoadError,
    Controller,
    Episodes,
    episode_metrics,
    episode_rows,
    expand_checkpoints,
    load_checkpoint_controller,
    per_start,
    pid_controller,
    rollout,
    run_controller,
    summarize,
)
from buv.experiments.scenarios import (
    SCENARIOS,
    Scenario,
    ScenarioError,
    condition_name,
    get_scenario,
    resolve_scenarios,
    scenario_names,
    scenario_table,
)

__all__ = [
    "CheckpointLoadError", "Controller", "Episodes", "SCENARIOS", "Scenario", "ScenarioError",
    "condition_name", "episode_metrics", "episode_rows", "expand_checkpoints", "get_scenario",
    "load_checkpoint_controller", "per_start", "pid_controller", "resolve_scenarios", "rollout",
    "run_controller", "scenario_names", "scenario_table", "summarize",
]
