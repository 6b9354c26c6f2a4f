"""The controllers ``python -m buv.eval`` compares: the PID baseline and trained checkpoints.

A controller is a named policy and the transforms it needs appended to the env it runs in; a
checkpoint's policy comes from ``buv.load_policy`` (deterministic) and is evaluated in the env
config it was trained with.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from buv.control import PIDConfig, make_pid
from buv.envs import EnvConfig
from buv.envs.config import controller_env
from buv.experiments.checkpoint_args import CheckpointLoadError, expand_checkpoints  # re-exported

__all__ = ["CheckpointLoadError", "Controller", "expand_checkpoints", "load_checkpoint_controller",
           "pid_controller"]


# --- controllers -----------------------------------------------------------------------------------
@dataclass
class Controller:
    """A named policy and how to attach it to an env.

    ``build(env_cfg) -> (policy, extra_transforms)``: a TensorDict module writing ``action`` and the
    transforms it needs appended to the env (the PID's state primer). ``base_env`` is the env config
    the controller was trained with (a checkpoint's) or ``None`` (use the evaluation's base).
    """

    label: str
    kind: str  # "pid" | "checkpoint"
    build: Callable[[EnvConfig], tuple[Any, list]]
    base_env: EnvConfig | None = None
    info: dict = field(default_factory=dict)


def pid_controller(pid_cfg: PIDConfig | None = None, label: str = "pid",
                   base_env: EnvConfig | None = None) -> Controller:
    """The eq. 17 PID as a complete policy: ``PIDSupervisor(..., out_key="action")`` with its
    primer appended to the env; ``control_dt`` and ``P_c`` are taken from the env it runs in."""
    pid_cfg = PIDConfig() if pid_cfg is None else pid_cfg
    pid_cfg.validate()

    def build(env_cfg: EnvConfig):
        pid = make_pid(pid_cfg, env_cfg.sim, env_cfg.task, out_key="action")
        return pid, [pid.make_primer()]

    base_env = None if base_env is None else controller_env(base_env)  # no residual PID under it
    return Controller(label, "pid", build, base_env, {"gains": pid_cfg.to_dict()})


# --- checkpoints ---------------------------------------------------------------------------------
def load_checkpoint_controller(path: str | Path, name: str = "best", label: str | None = None,
                               device: str = "cpu") -> Controller:
    """A trained actor (``buv.load_policy``: a run dir's ``best.pt``, else ``last.pt``;
    ``name="last"`` for the final one; or a ``.pt`` file), acting deterministically, evaluated in
    the env config it was trained with."""
    from buv.load import load_policy

    policy = load_policy(path, deterministic=True, device=device, name=name)
    cfg = policy.config
    if label is None:
        sup = "pid" if cfg.supervision.enabled else "nosup"
        label = f"{cfg.algo.name}-{sup}-s{cfg.seed}"
        exp = _experiment_of(Path(policy.info["run_dir"]))
        if exp:
            label = f"{exp}-{label}"
        if Path(policy.info["checkpoint"]).name == "last.pt":
            label += "-last"
    return Controller(label, "checkpoint", lambda env_cfg: (policy, []), cfg.env, policy.info)


def _experiment_of(run_dir: Path) -> str | None:
    """The ``experiment=<preset>`` override of a run (for labels), if any."""
    import yaml

    f = run_dir / ".hydra" / "overrides.yaml"
    if not f.is_file():
        return None
    try:
        overrides = yaml.safe_load(f.read_text()) or []
    except yaml.YAMLError:
        return None
    for o in overrides:
        if isinstance(o, str) and o.split("=", 1)[0].lstrip("+~") == "experiment":
            return o.split("=", 1)[1]
    return None
