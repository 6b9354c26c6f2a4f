"""``TrackingState``: the MDP observation of eq. 5/6, scaled for the networks, optionally with what a
memoryless policy needs to perceive motion (ours, not the paper's): the last executed fin command and
a history of the last k frames.

Eq. 5 alone cannot tell a target that moves with the vehicle from one the vehicle approaches (the
same dx, dy and own speed u), so a policy on it settles behind a moving target. Two frames tell the
relative motion apart; the previous command tells what the lagging fins are doing."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from buv.transforms.config import STATE_SIZE, ObservationConfig  # noqa: F401 -- STATE_SIZE re-exported


def observation_bounds(cfg: ObservationConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(low, high) [cfg.size], float32: the bounds the physics gives each entry. D is 0 or 1; the
    bearing is an atan2, in [-pi, pi] (scaled as ``TrackingState`` scales it, one float32 ulp of
    slack); an executed fin command is clipped to [-1, 1]. dx, dy, u and r have none: the target
    may stay out of view for ``task.lost_time`` (going anywhere in that time), the sensor noise of
    ``disturbance.state`` is Gaussian and a push's impulse has no cap, so they are +-inf."""
    inf = float("inf")
    bearing = torch.tensor(torch.pi, dtype=torch.float32) / torch.tensor(cfg.scale[2],
                                                                         dtype=torch.float32)
    bearing = float(torch.nextafter(bearing, torch.tensor(inf)))
    high = [1.0, inf, inf, bearing, inf, inf] + [1.0, 1.0] * cfg.previous_action
    low = [0.0, -inf, -inf, -bearing, -inf, -inf] + [-1.0, -1.0] * cfg.previous_action
    return (torch.tensor(low * cfg.history, dtype=torch.float32),
            torch.tensor(high * cfg.history, dtype=torch.float32))


def tracking_state(target_body: torch.Tensor, velocity: torch.Tensor, p_c: torch.Tensor,
                   inv_scale: torch.Tensor, tolerance: float) -> torch.Tensor:
    """Eq. 5 on plain tensors: ``target_body`` [..., 3] (x_o, y_o [m], bearing [rad]) and
    ``velocity`` [..., 3] (u, v [m/s], r [rad/s]) -> [..., 6]. ``TrackingState`` and the exported
    policy of ``buv.export`` both compute the observation with it."""
    dp = target_body[..., :2] - p_c
    d_flag = (dp.norm(dim=-1, keepdim=True) < tolerance).to(target_body.dtype)
    raw = torch.cat((dp, target_body[..., 2:3], velocity[..., 0:1], velocity[..., 2:3]), -1)
    return torch.cat((d_flag, raw * inv_scale), -1)


def stack_frames(frame: torch.Tensor, previous: torch.Tensor | None, history: int) -> torch.Tensor:
    """The observation of ``history`` frames, newest first: ``frame`` [..., F] followed by the
    newest ``history - 1`` frames of ``previous`` [..., F * history] (the last observation), or
    ``frame`` repeated where there is none (an episode's first step)."""
    if history == 1:
        return frame
    if previous is None:
        return frame.repeat(*(1,) * (frame.ndim - 1), history)
    return torch.cat((frame, previous[..., :frame.shape[-1] * (history - 1)]), -1)


class TrackingState(Transform):
    """Writes ``observation`` = [D, dx/s1, dy/s2, dpsi/s3, u/s4, r/s5] (eq. 5) from the raw keys,
    and with ``cfg.previous_action`` the executed ``fin_command`` after it; with ``cfg.history``
    = k > 1, the last k such frames, newest first (eq. 5 stays the first 6 entries).

    dx, dy are the target's body-frame position minus P_c; dpsi is its bearing minus psi_c = 0;
    D is 1 while ||(dx, dy)|| < tolerance (eq. 2). D is computed from the ``target_body`` this
    transform sees, so a state disturbance placed before it corrupts D consistently.

    The history lives in the tensordict, not in the transform: a step stacks its frame on the
    ``observation`` of the step's input (the last one), a reset repeats the first frame. So a
    partial reset, a replay buffer and a checkpoint need nothing of this transform's.
    """

    def __init__(self, workspace_center: tuple[float, float], tolerance: float,
                 cfg: ObservationConfig | None = None, out_key: str = "observation"):
        cfg = ObservationConfig() if cfg is None else cfg
        in_keys = ["target_body", "vehicle_velocity"] + ["fin_command"] * cfg.previous_action
        super().__init__(in_keys=in_keys, out_keys=[out_key])
        self.register_buffer("p_c", torch.tensor(workspace_center, dtype=torch.float32))
        self.register_buffer("inv_scale", 1.0 / torch.tensor(cfg.scale, dtype=torch.float32))
        self.tolerance = float(tolerance)
        self.out_key = out_key
        self.previous_action, self.history, self.size = cfg.previous_action, cfg.history, cfg.size

    def _frame(self, td) -> torch.Tensor:
        frame = tracking_state(td.get("target_body"), td.get("vehicle_velocity"),
                               self.p_c, self.inv_scale, self.tolerance)
        if self.previous_action:
            frame = torch.cat((frame, td.get("fin_command")), -1)
        return frame

    @property
    def mdp_prev_keys(self) -> tuple[str, ...]:
        """Entries of the step's input that ``mdp_step`` reads: the last observation, if stacked."""
        return (self.out_key,) if self.history > 1 else ()

    # The transform on plain mappings of tensors (see ``TrackingReward.mdp_step``): ``_step`` and
    # ``_reset`` apply these, and ``buv.make_env``'s fused step calls them on dicts.
    def mdp_step(self, prev, nxt) -> dict[str, torch.Tensor]:
        """The entries this transform adds to the step's output ``nxt`` (``prev``: the step's input)."""
        frame = self._frame(nxt)
        previous = prev.get(self.out_key, None) if self.history > 1 else None
        if self.history > 1 and previous is None:
            raise KeyError(f"history={self.history}: the step's input must carry the last "
                           f"{self.out_key!r} (what reset or the last step returned), whose "
                           "frames the new observation continues")
        if previous is not None and previous.shape[-1] != self.size:
            raise ValueError(f"the step's input has an {self.out_key!r} of {previous.shape[-1]} "
                             f"entries; this env's observation has {self.size} "
                             f"(history={self.history} frames of {frame.shape[-1]})")
        return {self.out_key: stack_frames(frame, previous, self.history)}

    def mdp_reset(self, nxt) -> dict[str, torch.Tensor]:
        """The first observation of an episode, for every row of a reset's output ``nxt``."""
        return {self.out_key: stack_frames(self._frame(nxt), None, self.history)}

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        return td.update(self.mdp_reset(td))

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict.update(self.mdp_step(tensordict, next_tensordict))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_key] = Unbounded(
            shape=(*observation_spec.shape, self.size), dtype=torch.float32,
            device=observation_spec.device)
        return observation_spec
