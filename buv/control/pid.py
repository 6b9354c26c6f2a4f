"""The PID supervisor of eq. 17: a yaw PID on the target's bearing and a surge PID on its range error.

    f_r1 = P_r dpsi + I_r int dpsi + D_r d(dpsi)/dt,   f_r2 = -f_r1
    f_x1 = f_x2 = P_x dx + I_x int dx + D_x d(dx)/dt
    f1 = rho_r1 f_r1 + rho_x1 f_x1,   f2 = rho_r2 f_r2 + rho_x2 f_x2,   both clipped to [-1, 1]

``dpsi`` is the target's bearing ``atan2(y_o, x_o)`` [rad] (the body frame is Fossen's: y to
starboard, so ``dpsi > 0`` means the target is to the right) and ``dx = x_o - x_c`` [m] the
target's distance ahead minus the workspace centre's. Fin 1 is the left fin, fin 2 the right one
and a stronger left fin turns the vehicle right, so with positive gains a target to starboard gives
``f1 > f2`` (turn towards it), a target too far ahead gives both fins forward and a target too
close both backward.

The derivative terms may be low-pass filtered (``PIDConfig.d_filter`` = tau [s] > 0): the
derivative used is ``D_f[t] = a D_f[t-1] + (1 - a) d[t]`` with ``a = tau / (tau + control_dt)``
(backward-Euler discretisation of ``tau dD_f/dt + D_f = d``), ``d`` the finite-difference
derivative. ``tau = 0`` (the default) is no filter: ``D_f = d``, the unfiltered law bit for bit.

The controller is recurrent: the integrals and the previous errors (for the derivative) live in the
tensordict under ``pid_state`` [N, 5] = (int dpsi [rad s], int dx [m s], previous dpsi [rad],
previous dx [m], has_prev flag as float) -- with the filter, [N, 7]: the filtered d(dpsi)/dt
[rad/s] and d(dx)/dt [m/s] appended (``PIDSupervisor.state_dim``; the unfiltered layout is the
one checkpoints of earlier runs carry) -- read from the root and written to ``("next", "pid_state")``
-- TorchRL's ``LSTMModule`` pattern -- so that the state resets with the environment. Append
``PIDSupervisor.make_primer()`` to the env to declare the key and zero it at (partial) resets.
The derivative on the first step after a reset is 0 (has_prev = 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.data import Unbounded
from torchrl.envs import TensorDictPrimer

from buv.control.config import GAIN_NAMES, WEIGHT_NAMES, PIDConfig
from buv.sim.frames import ssa

if TYPE_CHECKING:
    from buv.sim.params import SimConfig

STATE_DIM = 5  # int_dpsi, int_dx, prev_dpsi, prev_dx, has_prev
FILTERED_STATE_DIM = 7  # ... and the filtered der_r, der_x (d_filter > 0)
INT_DPSI, INT_DX, PREV_DPSI, PREV_DX, HAS_PREV, DER_R, DER_X = range(FILTERED_STATE_DIM)


class PIDSupervisor(TensorDictModuleBase):
    """Batched PID of eq. 17 as a TensorDict module.

    Reads ``target_key`` [N, 3] (x_o, y_o [m], bearing [rad]) and ``state_key`` [N, state_dim] (zeros if
    absent), writes the clipped fin frequencies [N, 2] to ``out_key`` and the updated state to
    ``("next", state_key)``. With ``out_key="action"`` it is a complete policy for
    ``BUVTrackingEnv``.

    Args:
        config: gains and weights (validated).
        control_dt: the control period [s] (``sim.control_dt``): integration and differencing step.
        workspace_center: P_c = (x_c, y_c) [m] in the body frame; only x_c enters eq. 17.
        target_key, state_key, out_key: tensordict keys.
        gains: optional tensor overriding the config's gains, [6] or [N, 6] in the order
            (P_r, I_r, D_r, P_x, I_x, D_x) -- one gain set per vehicle, for vectorised tuning.
    """

    def __init__(self, config: PIDConfig | None = None, control_dt: float = 0.25,
                 workspace_center: Sequence[float] = (0.4, 0.0), *,
                 target_key: NestedKey = "target_body", state_key: NestedKey = "pid_state",
                 out_key: NestedKey = "pid_action", gains: torch.Tensor | None = None):
        super().__init__()
        config = PIDConfig() if config is None else config
        if not (math.isfinite(control_dt) and control_dt > 0):
            raise ValueError(f"control_dt={control_dt!r} is not allowed: control_dt must be a "
                             "finite number > 0 [s]")
        if len(workspace_center) != 2:
            raise ValueError(f"workspace_center={workspace_center!r} is not allowed: "
                             "workspace_center must be (x_c, y_c) in m")
        self.config = config
        self.control_dt = float(control_dt)
        self.x_c = float(workspace_center[0])
        self.d_alpha = config.d_filter / (config.d_filter + self.control_dt)  # 0: no filter
        self.state_dim = FILTERED_STATE_DIM if self.d_alpha > 0 else STATE_DIM
        self.target_key, self.state_key, self.out_key = target_key, state_key, out_key
        self.in_keys = [target_key, state_key]
        state_next = ("next", *state_key) if isinstance(state_key, tuple) else ("next", state_key)
        self.out_keys = [out_key, state_next]
        if gains is None:
            g = torch.tensor(config.gains(), dtype=torch.float32)
        else:
            g = torch.as_tensor(gains, dtype=torch.float32)
            if g.shape[-1:] != (6,) or g.ndim > 2:
                raise ValueError(f"gains has shape {tuple(g.shape)}; expected (6,) or (N, 6): "
                                 "(P_r, I_r, D_r, P_x, I_x, D_x)")
            if not (torch.isfinite(g).all() and (g >= 0).all()):
                raise ValueError("gains must be finite and >= 0")
        self.register_buffer("gains", g)
        self.register_buffer("weights", torch.tensor(
            [getattr(config, n) for n in WEIGHT_NAMES], dtype=torch.float32))
        self.register_buffer("int_limits", torch.tensor(
            [config.int_limit_r, config.int_limit_x], dtype=torch.float32))

    # --- the control law ----------------------------------------------------------------------
    def control(self, target_body: torch.Tensor, state: torch.Tensor, clip: bool = True
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Eq. 17 on tensors: returns (action [..., 2] in [-1, 1], new state [..., state_dim]);
        ``clip=False`` returns the weighted sums before eq. 17's clip (``env.residual.before_clip``
        adds its correction there)."""
        dt = self.control_dt
        g = self.gains
        p_r, i_r, d_r, p_x, i_x, d_x = g.unbind(-1)
        rho_r1, rho_r2, rho_x1, rho_x2 = self.weights.unbind(-1)
        dpsi = target_body[..., 2]
        dx = target_body[..., 0] - self.x_c
        lim_r, lim_x = self.int_limits.unbind(-1)
        int_r = (state[..., INT_DPSI] + dpsi * dt).clamp(-lim_r, lim_r)
        int_x = (state[..., INT_DX] + dx * dt).clamp(-lim_x, lim_x)
        has_prev = state[..., HAS_PREV] > 0.5
        zero = torch.zeros_like(dpsi)
        der_r = torch.where(has_prev, ssa(dpsi - state[..., PREV_DPSI]) / dt, zero)
        der_x = torch.where(has_prev, (dx - state[..., PREV_DX]) / dt, zero)
        kept = (int_r, int_x, dpsi, dx, torch.ones_like(dpsi))
        if self.d_alpha > 0:
            a = self.d_alpha
            der_r = a * state[..., DER_R] + (1 - a) * der_r
            der_x = a * state[..., DER_X] + (1 - a) * der_x
            kept += (der_r, der_x)
        f_r1 = p_r * dpsi + i_r * int_r + d_r * der_r
        f_r2 = -f_r1
        f_x1 = p_x * dx + i_x * int_x + d_x * der_x
        f_x2 = f_x1
        f1 = rho_r1 * f_r1 + rho_x1 * f_x1
        f2 = rho_r2 * f_r2 + rho_x2 * f_x2
        action = torch.stack((f1, f2), -1)
        if clip:
            action = action.clamp(-1.0, 1.0)
        new_state = torch.stack(kept, -1)
        return action, new_state

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tb = tensordict.get(self.target_key)
        state = tensordict.get(self.state_key, None)
        if state is None:
            state = torch.zeros(*tb.shape[:-1], self.state_dim, dtype=tb.dtype, device=tb.device)
        action, new_state = self.control(tb, state)
        tensordict.set(self.out_key, action)
        tensordict.set(self.out_keys[1], new_state)
        return tensordict

    # --- environment side ------------------------------------------------------------------------
    def make_primer(self) -> TensorDictPrimer:
        """A ``TensorDictPrimer`` declaring ``state_key`` [state_dim] (expanded to the env's batch),
        zeroed at every reset, partial resets included (the unreset vehicles keep theirs)."""
        return TensorDictPrimer({self.state_key: Unbounded(shape=(self.state_dim,))},
                                default_value=0.0, expand_specs=True)


def make_pid(config: PIDConfig | None, sim: SimConfig, task, *,
             out_key: NestedKey = "pid_action", gains: torch.Tensor | None = None
             ) -> PIDSupervisor:
    """The eq. 17 supervisor for the env that ``sim`` and ``task`` (the env's ``TaskConfig``; the
    control layer sits below the envs) configure: its control period and its workspace centre P_c. ``out_key="action"`` makes it a complete policy (the PID
    baseline); ``gains`` as in ``PIDSupervisor``."""
    return PIDSupervisor(config, sim.control_dt, task.workspace_center, out_key=out_key,
                         gains=gains)


__all__ = ["FILTERED_STATE_DIM", "GAIN_NAMES", "PIDConfig", "PIDSupervisor", "STATE_DIM",
           "WEIGHT_NAMES", "make_pid"]
