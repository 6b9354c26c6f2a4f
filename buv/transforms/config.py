"""The MDP transforms' part of the training schema (``env.observation``, ``env.reward``,
``env.shaping``, ``env.disturbance``, ``env.residual``), apart from the transforms so that ``buv.config`` is built
without torch."""

from __future__ import annotations

from dataclasses import dataclass, field

from buv.control.config import PIDConfig
from buv.validation import check, integer, join, number, positive

STATE_SIZE = 6  # |s| of eq. 6: [D, dx, dy, dpsi, u, r]


@dataclass
class ObservationConfig:
    """Scales that bring each state component of eq. 5 to order one (no raw mm into an MLP)."""

    scale: list[float] = field(default_factory=lambda: [0.4, 0.3, 0.8, 0.15, 0.4])  # dx [m], dy [m], dpsi [rad], u [m/s], r [rad/s]
    previous_action: bool = False  # append the fin command executed last (fin_command [2]) to each frame
    history: int = 1  # k: the observation stacks the last k frames, newest first (1 = eq. 5's alone)

    def validate(self, prefix: str = "observation") -> None:
        check(join(prefix, "scale"), self.scale,
              len(self.scale) == 5 and all(0 < s < float("inf") for s in self.scale),
              "five finite numbers > 0 for dx, dy, dpsi, u, r")
        integer(join(prefix, "history"), self.history, 1, 64)

    @property
    def frame_size(self) -> int:
        """Entries of one frame: eq. 5's 6, plus the 2 fin commands with ``previous_action``."""
        return STATE_SIZE + 2 * self.previous_action

    @property
    def size(self) -> int:
        """Entries of the observation: ``history`` frames."""
        return self.frame_size * self.history


@dataclass
class RewardConfig:
    """Weights of eq. 7: r = r0 D - rho1 |dpsi| - rho2 ||dP|| - v^T rho3 v (+ lost penalty)."""

    r0: float = 1.0  # r_0: bonus while the target is within tolerance (eq. 7)
    rho1: float = 0.5  # rho_1 [1/rad]: weight of the heading error |dpsi|
    rho2: float = 2.0  # rho_2 [1/m]: weight of the position error ||dP||
    rho3: list[float] = field(default_factory=lambda: [1.0, 1.0])  # rho_3 = diag(u, r) [SI]: energy regulariser on v = [u, r_z]
    lost_penalty: float = -50.0  # added once when the target is lost (termination); ~ -1/(1 - gamma) for the default gamma 0.98: losing the target must not pay
    train_rho2: float = 0.0  # [1/m] training only: added to rho_2 in the reward the agent learns from, so a millimetre of tracking error weighs more against the in-tolerance bonus; every evaluation reports eq. 7 with rho_2 alone

    def validate(self, prefix: str = "reward") -> None:
        number(join(prefix, "r0"), self.r0)
        for name in ("rho1", "rho2", "train_rho2"):
            number(join(prefix, name), getattr(self, name), lo=0)
        check(join(prefix, "rho3"), self.rho3,
              len(self.rho3) == 2 and all(0 <= w < float("inf") for w in self.rho3),
              "two finite weights >= 0 for u^2 and r^2")
        number(join(prefix, "lost_penalty"), self.lost_penalty, hi=0)


@dataclass
class ShapingConfig:
    """Eq. 21: f_hat = sign(f) round(10 k a^(b^|f|)) / 10 for 0.1 <= |f| <= 1, round(10 f) / 10 below."""

    gompertz: bool = False  # apply the shaping to the executed action
    k: float = 0.0577  # Gompertz asymptote k (eq. 21)
    a: float = 1.5974  # Gompertz a (eq. 21)
    b: float = 5.0  # Gompertz b (eq. 21)
    quantum: float = 0.1  # the fins' frequency precision

    def validate(self, prefix: str = "shaping") -> None:
        for name in ("k", "a", "b", "quantum"):
            positive(join(prefix, name), getattr(self, name))


@dataclass
class ResidualConfig:
    """A residual action space (ours, not the paper's): the agent's action is a correction to the
    PID of eq. 17, which runs inside the env on the observed target. The executed fin command is
    ``clip(pid + scale * action, -1, 1)``; with a zero action the vehicle is the PID's."""

    enabled: bool = False  # add the PID's command to the agent's action
    scale: float = 1.0  # the correction's range: scale * action, action in [-1, 1]
    # Add the correction to eq. 17's sums before their clip to [-1, 1] (not to the clipped
    # command): where the PID saturates, a correction moves the command only by what it takes off
    # the PID's excess, so the agent cannot slow a PID that is driving flat out after a far or
    # moving target; near the target (no saturation) the two are the same.
    before_clip: bool = False
    # Training only: subtract penalty * ||scale * action||^2 (the correction's squared size, in
    # fin-command units) from the reward the agent learns from, so a correction that buys no
    # reward is driven to zero and the policy falls back on the PID where the PID is enough. The
    # evaluations (``buv.evaluation.fixed_starts`` / ``random_starts``) set it to 0: every reported
    # reward is eq. 7's, the PID's and the policy's alike.
    penalty: float = 0.0
    pid: PIDConfig = field(default_factory=PIDConfig)  # the gains of the PID inside the env

    def validate(self, prefix: str = "residual") -> None:
        positive(join(prefix, "scale"), self.scale)
        number(join(prefix, "penalty"), self.penalty, 0, unit="(a weight on the squared correction)")
        self.pid.validate(join(prefix, "pid"))


def _validate_event(prefix: str, cfg) -> None:
    number(join(prefix, "prob"), cfg.prob, 0, 1, unit="(a probability per control step)")
    integer(join(prefix, "duration"), cfg.duration, 1)
    number(join(prefix, "episode_prob"), cfg.episode_prob, 0, 1,
           unit="(the chance that an episode has this disturbance at all)")
    number(join(prefix, "gain_min"), cfg.gain_min, 0, 1,
           unit="(each episode's magnitude is uniform in [gain_min, 1] x the configured one)")


@dataclass
class StateDisturbanceConfig:
    """Gaussian noise on the observed target position (Table III: 50 mm std)."""

    enabled: bool = False
    prob: float = 0.05  # chance per control step that an event starts
    duration: int = 4  # [control steps] length of an event; fresh noise every step of it
    std_mm: float = 50.0  # [mm] std of the noise on x_o and y_o (the paper's 50 mm)
    episode_prob: float = 1.0  # chance that a (vehicle, episode) has these events at all (training mixes)
    gain_min: float = 1.0  # each episode's magnitude is uniform in [gain_min, 1] x the configured one

    def validate(self, prefix: str = "disturbance.state") -> None:
        _validate_event(prefix, self)
        number(join(prefix, "std_mm"), self.std_mm, lo=0, unit="[mm]")


@dataclass
class ControlDisturbanceConfig:
    """Gaussian noise on the executed fin frequencies. The paper prints "0.5" with unclear units;
    we read it as 0.5 in the action's own units (frequencies in [-1, 1])."""

    enabled: bool = False
    prob: float = 0.05  # chance per control step that an event starts
    duration: int = 4  # [control steps]
    std: float = 0.5  # std of the noise added to each fin frequency (then clipped to [-1, 1])
    episode_prob: float = 1.0  # chance that a (vehicle, episode) has these events at all (training mixes)
    gain_min: float = 1.0  # each episode's magnitude is uniform in [gain_min, 1] x the configured one

    def validate(self, prefix: str = "disturbance.control") -> None:
        _validate_event(prefix, self)
        number(join(prefix, "std"), self.std, lo=0)


@dataclass
class PushConfig:
    """Random external force and moment impulses on the body, held for ``duration`` steps."""

    enabled: bool = False
    prob: float = 0.02  # chance per control step that a push starts
    duration: int = 2  # [control steps] a push lasts duration * control_dt seconds
    force: float = 1.0  # [N] force magnitude, in a uniformly random body-frame direction
    moment: float = 0.1  # [N m] yaw moment, uniform in [-moment, moment]
    episode_prob: float = 1.0  # chance that a (vehicle, episode) has these events at all (training mixes)
    gain_min: float = 1.0  # each episode's magnitude is uniform in [gain_min, 1] x the configured one

    def validate(self, prefix: str = "disturbance.push") -> None:
        _validate_event(prefix, self)
        number(join(prefix, "force"), self.force, lo=0, unit="[N]")
        number(join(prefix, "moment"), self.moment, lo=0, unit="[N m]")


@dataclass
class DisturbanceConfig:
    state: StateDisturbanceConfig = field(default_factory=StateDisturbanceConfig)
    control: ControlDisturbanceConfig = field(default_factory=ControlDisturbanceConfig)
    push: PushConfig = field(default_factory=PushConfig)

    def validate(self, prefix: str = "disturbance") -> None:
        self.state.validate(join(prefix, "state"))
        self.control.validate(join(prefix, "control"))
        self.push.validate(join(prefix, "push"))


__all__ = ["STATE_SIZE", "ControlDisturbanceConfig", "DisturbanceConfig", "ObservationConfig",
           "PushConfig", "ResidualConfig", "RewardConfig", "ShapingConfig",
           "StateDisturbanceConfig"]
