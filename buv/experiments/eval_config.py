"""What ``python -m buv.eval`` is asked (``buv/conf/eval.yaml``): its config, checked before
anything is built. Imports no torch, so a bad value or a TAB completion answers at once."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from buv.control import PIDConfig
from buv.validation import ConfigError, check, choice, integer, number

CONTROLLERS = ("auto", "pid", "checkpoint", "both")


class EvalError(ConfigError):
    """A bad evaluation request (the message says what is wrong and what is allowed)."""


@dataclass
class EvalRunConfig:
    """``python -m buv.eval`` (``buv/conf/eval.yaml``)."""

    num_threads: int = 1  # torch intra-op threads (keep 1 on a busy 2-core box)
    controller: str = "auto"  # auto (both if a checkpoint is given, else pid) | pid | checkpoint | both
    checkpoint: Any = None  # a run dir, a .pt file or a sweep dir (all its runs), or a list of them
    checkpoint_name: str = "best"  # best (checkpoints/best.pt, else last.pt) | last
    scenarios: Any = field(default_factory=lambda: ["static"])  # names, a list, or all
    gompertz: Any = False  # false | true | both: eq. 21's deployment shaping on the executed action
    episodes: int | None = None  # repeats per start (None: the scenario's default)
    max_steps: int | None = None  # [control steps] episode length (None: the scenario's)
    seed: int = 0  # evaluation seed: the env seeds of the fixed-start set (stream "starts") and of the test set (stream "test"); every controller sees the same draws
    test_starts: int = 64  # held-out random starts inside the camera's view per condition (0: none)
    hold_min: float = 0.95  # success needs this hold fraction (buv.evaluation)
    device: str = "cpu"
    pid: PIDConfig = field(default_factory=PIDConfig)  # the PID baseline's gains (eq. 17)
    env: dict[str, Any] = field(default_factory=dict)  # extra env overrides (dotted keys), applied last
    plots: bool = True  # write the PNGs
    plot_episode: int = 0  # which episode the fins plot shows
    video: bool = False  # one MP4 per condition, the controllers side by side (episode plot_episode; the [video] extra)

    def gompertz_modes(self) -> list[bool]:
        g = self.gompertz
        if isinstance(g, str):
            low = g.strip().lower()
            if low == "both":
                return [False, True]
            if low in ("true", "on", "1", "yes"):
                return [True]
            if low in ("false", "off", "0", "no"):
                return [False]
        elif isinstance(g, bool):
            return [g]
        raise EvalError(f"gompertz={g!r} is not allowed: gompertz must be false, true or both")

    def scenario_list(self) -> list:
        """The scenarios named (``buv.experiments.scenarios``; an unknown name raises
        ``ScenarioError`` listing the known ones)."""
        from buv.experiments.scenarios import resolve_scenarios

        s = self.scenarios
        return resolve_scenarios(s if isinstance(s, str) else list(s))

    def checkpoint_paths(self) -> list:
        """The checkpoint files or run dirs named, a sweep dir expanded to its runs (a path that
        does not exist raises ``CheckpointLoadError``)."""
        from buv.experiments.checkpoint_args import expand_checkpoints

        ck = self.checkpoint
        if not ck:
            return []
        return expand_checkpoints([str(p) for p in ck] if isinstance(ck, (list, tuple)) else str(ck))

    def validate(self) -> None:
        """Each field by ``buv.validation`` (a bad value raises ``ConfigError`` naming its key)."""
        choice("controller", self.controller, CONTROLLERS)
        choice("checkpoint_name", self.checkpoint_name, ("best", "last"))
        check("checkpoint", self.checkpoint,
              self.controller not in ("checkpoint", "both") or bool(self.checkpoint),
              f"a run dir or .pt file (controller={self.controller} needs checkpoint)")
        integer("test_starts", self.test_starts, lo=0)
        number("hold_min", self.hold_min, 0, 1)
        for key in ("episodes", "max_steps"):
            if getattr(self, key) is not None:
                integer(key, getattr(self, key), lo=1)
        self.gompertz_modes()
        self.pid.validate("pid")


def load_eval_config(cfg) -> EvalRunConfig:
    """Hydra's composed config (or a mapping) -> ``EvalRunConfig`` (unknown keys fail)."""
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    schema = OmegaConf.structured(EvalRunConfig)
    node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg or {}))
    if "hydra" in node:
        node = OmegaConf.masked_copy(node, [k for k in node.keys() if k != "hydra"])
    try:
        out = OmegaConf.to_object(OmegaConf.merge(schema, node))
    except OmegaConfBaseException as err:
        raise EvalError(str(err).splitlines()[0]) from err
    for k in ("checkpoint", "scenarios", "gompertz", "env"):
        v = getattr(out, k)
        if type(v).__name__ in ("ListConfig", "DictConfig"):
            setattr(out, k, OmegaConf.to_container(v, resolve=True))
    return out
