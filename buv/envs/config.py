"""The env's part of the training schema (``EnvConfig``: the simulator, the task and the MDP
transforms' sections), apart from the env so that ``buv.config`` is built without torch."""

from __future__ import annotations

from dataclasses import dataclass, field

from buv.envs.task import TaskConfig, check_starts_in_view
from buv.sim.params import SimConfig
from buv.transforms.config import DisturbanceConfig, ObservationConfig, RewardConfig, ShapingConfig
from buv.validation import join


@dataclass
class EnvConfig:
    """Everything that defines the environment a policy sees (Hydra: ``env.*``)."""

    sim: SimConfig = field(default_factory=SimConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    shaping: ShapingConfig = field(default_factory=ShapingConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)

    def validate(self, prefix: str = "") -> None:
        """Every section (keys under ``prefix``: "" for ``make_env``'s keyword arguments, "env"
        in the training config), then the plant's RK4 stability with the pushes it will get."""
        self.task.validate(join(prefix, "task"))
        self.observation.validate(join(prefix, "observation"))
        self.reward.validate(join(prefix, "reward"))
        self.shaping.validate(join(prefix, "shaping"))
        self.disturbance.validate(join(prefix, "disturbance"))
        push = self.disturbance.push
        self.sim.validate(join(prefix, "sim"), *((push.force, push.moment) if push.enabled
                                                 else (0.0, 0.0)))
        check_starts_in_view(self.task.start, self.sim.camera, join(prefix, "task.start"))


__all__ = ["EnvConfig"]
