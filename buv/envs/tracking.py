"""``BUVTrackingEnv``: N simulated BUVs as one batched TorchRL environment.

The env emits raw physical quantities (SI units); the MDP of section III (observation eq. 5,
reward eq. 7) is built on top by the transforms in ``buv.transforms`` -- see ``buv.make_env``.
Its own ``reward`` is always 0 (TorchRL requires one); use ``TrackingReward``.

Actions are the two fin frequencies in [-1, 1] (sign = wave direction). Values outside are
clipped; an action of the wrong shape or with NaN/inf raises ``ValueError``. An optional
``external_wrench`` entry [N, 3] (body-frame force X, Y [N] and moment N [N m]) in the input
tensordict is applied over the step (pushes; see ``buv.transforms.RandomPush``).
"""

from __future__ import annotations

import math
import numbers

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from buv.envs.task import TaskConfig
from buv.sim import BUVSimulator, SimConfig
from buv.sim.camera import in_view

RAW_KEYS = (
    "vehicle_pose", "vehicle_velocity", "fin_frequency", "fin_command", "target_body",
    "target_world", "in_view", "in_tolerance", "time_out_of_view", "step_count",
)


class BUVTrackingEnv(EnvBase):
    """Batched target-tracking env (``batch_size=[num_envs]``) over ``BUVSimulator``.

    Observation keys, per vehicle:
      vehicle_pose [3]      x, y [m], psi [rad] in the world frame (NED: y east, psi clockwise)
      vehicle_velocity [3]  u, v [m/s], r [rad/s] in the body frame
      fin_frequency [2]     the fins' actual frequencies (after the first-order lag)
      fin_command [2]       the command last executed (the clipped action)
      target_body [3]       x_o, y_o [m] in the body frame, bearing psi_o = atan2(y_o, x_o) [rad]
      target_world [2]      the target's world position [m]
      in_view [1] bool      the camera sees the target
      in_tolerance [1] bool ||P_o - P_c|| < tolerance (eq. 2): the paper's D flag
      time_out_of_view [1]  [s] since the target was last seen
      step_count [1] int64  control steps in this episode
    ``terminated`` when the target has been out of view longer than ``task.lost_time``;
    ``truncated`` at ``task.max_steps``.
    """

    batch_locked = True
    CANDIDATES = 8  # random starts drawn per reset vehicle for the in-view rejection

    def __init__(self, sim: SimConfig | None = None, task: TaskConfig | None = None,
                 num_envs: int = 1, device: torch.device | str = "cpu", seed: int | None = None,
                 check_actions: bool = True):
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is not allowed: num_envs must be an int >= 1")
        sim = SimConfig() if sim is None else sim
        task = TaskConfig() if task is None else task
        super().__init__(device=device, batch_size=torch.Size([int(num_envs)]))
        self.sim_cfg, self.task = sim, task
        self.num_envs = num_envs = int(num_envs)
        self.check_actions = check_actions
        self.sim = BUVSimulator(sim, task.target, num_envs, self.device)
        self.rng = torch.Generator(device=self.device)
        self._set_seed(seed)
        dev, f32 = self.device, torch.float32
        self._p_c = torch.tensor(task.workspace_center_mm, device=dev, dtype=f32) / 1000.0
        self._tol = task.tolerance_mm / 1000.0
        self._fixed = torch.tensor(task.start.fixed_mm, device=dev, dtype=f32) / 1000.0
        n = num_envs
        self.step_count = torch.zeros(n, 1, dtype=torch.int64, device=dev)
        self.time_out_of_view = torch.zeros(n, 1, dtype=f32, device=dev)
        self.fin_command = torch.zeros(n, 2, dtype=f32, device=dev)
        self._make_specs()

    # --- specs ------------------------------------------------------------------------------
    def _make_specs(self) -> None:
        b, dev = self.batch_size, self.device

        def box(*shape):
            return Unbounded(shape=(*b, *shape), device=dev, dtype=torch.float32)

        def flag():
            return Bounded(0, 1, shape=(*b, 1), device=dev, dtype=torch.bool)

        self.observation_spec = Composite(
            vehicle_pose=box(3),
            vehicle_velocity=box(3),
            fin_frequency=Bounded(-1.0, 1.0, shape=(*b, 2), device=dev, dtype=torch.float32),
            fin_command=Bounded(-1.0, 1.0, shape=(*b, 2), device=dev, dtype=torch.float32),
            target_body=box(3),
            target_world=box(2),
            in_view=flag(),
            in_tolerance=flag(),
            time_out_of_view=box(1),
            step_count=Unbounded(shape=(*b, 1), device=dev, dtype=torch.int64),
            shape=b, device=dev,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*b, 2), device=dev, dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(*b, 1), device=dev, dtype=torch.float32)
        self.done_spec = Composite(
            done=flag(), terminated=flag(), truncated=flag(), shape=b, device=dev)

    # --- seeding ----------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        self.rng.manual_seed(int(seed))

    # --- start states -----------------------------------------------------------------------
    def _start_poses(self, idx: torch.Tensor) -> torch.Tensor:
        """[len(idx), 3] start poses for the vehicles ``idx`` being reset."""
        st = self.task.start
        m, dev = idx.shape[0], self.device
        if st.mode == "fixed":
            xy = self._fixed[idx % self._fixed.shape[0]]
            return torch.cat((xy, torch.full((m, 1), st.heading, device=dev)), -1)

        # Rejection sampling in one pass: CANDIDATES draws per vehicle, keep the first whose
        # target is in view (a retry round only for the rare vehicle with none).
        pose = torch.empty(m, 3, device=dev)
        todo = torch.arange(m, device=dev)
        for _ in range(10):
            k = todo.shape[0]
            u = torch.rand(k, self.CANDIDATES, 3, generator=self.rng, device=dev)
            cand = torch.stack((
                st.x_min + (st.x_max - st.x_min) * u[..., 0],
                st.y_min + (st.y_max - st.y_min) * u[..., 1],
                st.heading + st.heading_jitter * (2 * u[..., 2] - 1),
            ), -1)
            ok = self._sees_origin(cand)
            first = ok.to(torch.int8).argmax(-1)
            pose[todo] = cand[torch.arange(k, device=dev), first]
            todo = todo[~ok.any(-1)]
            if todo.numel() == 0:
                break
        return pose

    def _sees_origin(self, pose: torch.Tensor) -> torch.Tensor:
        """Whether a vehicle at ``pose`` [..., 3] sees the target at the world origin."""
        cos, sin = torch.cos(pose[..., 2]), torch.sin(pose[..., 2])
        dx, dy = -pose[..., 0], -pose[..., 1]
        body = torch.stack((cos * dx + sin * dy, -sin * dx + cos * dy), -1)
        return in_view(body, self.sim_cfg.camera)

    # --- observation ------------------------------------------------------------------------
    def _observe(self, tb: torch.Tensor, seen: torch.Tensor) -> TensorDict:
        err = tb[:, :2] - self._p_c
        in_tol = (err.norm(dim=-1, keepdim=True) < self._tol)
        return TensorDict({
            "vehicle_pose": self.sim.pose.contiguous(),
            "vehicle_velocity": self.sim.velocity.contiguous(),
            "fin_frequency": self.sim.fins.contiguous(),
            "fin_command": self.fin_command,
            "target_body": tb,
            "target_world": self.sim.target.pos,
            "in_view": seen,
            "in_tolerance": in_tol,
            "time_out_of_view": self.time_out_of_view,
            "step_count": self.step_count,
        }, batch_size=self.batch_size, device=self.device)

    # --- EnvBase hooks ----------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
        if mask is None:
            mask = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        else:
            mask = mask.reshape(self.num_envs)
        idx = mask.nonzero().squeeze(-1)
        pose = self.sim.pose.clone()
        pose[idx] = self._start_poses(idx)
        self.sim.reset(mask, pose, self.rng)
        m = mask[:, None]
        self.step_count = torch.where(m, torch.zeros_like(self.step_count), self.step_count)
        self.time_out_of_view = torch.where(m, torch.zeros_like(self.time_out_of_view),
                                            self.time_out_of_view)
        self.fin_command = torch.where(m, torch.zeros_like(self.fin_command), self.fin_command)
        tb = self.sim.target_body()
        out = self._observe(tb, self.sim.target_in_view(tb)[:, None])
        false = torch.zeros(self.num_envs, 1, dtype=torch.bool, device=self.device)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _validate_action(self, action: torch.Tensor) -> None:
        if action.shape != (self.num_envs, 2):
            raise ValueError(
                f"action has shape {tuple(action.shape)}; expected ({self.num_envs}, 2): "
                "the two fin frequencies [f1, f2] of each vehicle")
        if not torch.isfinite(action).all():
            bad = (~torch.isfinite(action)).any(-1).nonzero().flatten().tolist()
            raise ValueError(f"action contains NaN or inf for vehicles {bad[:10]}; "
                             "fin frequencies must be finite numbers in [-1, 1]")

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        if self.check_actions:
            self._validate_action(action)
        cmd = action.clamp(-1.0, 1.0)
        self.sim.step(cmd, tensordict.get("external_wrench", None), self.rng)
        self.fin_command = cmd
        self.step_count = self.step_count + 1
        tb = self.sim.target_body()
        seen = self.sim.target_in_view(tb)[:, None]
        self.time_out_of_view = torch.where(
            seen, torch.zeros_like(self.time_out_of_view),
            self.time_out_of_view + self.sim_cfg.control_dt)
        out = self._observe(tb, seen)
        terminated = self.time_out_of_view > self.task.lost_time + 1e-6
        truncated = self.step_count >= self.task.max_steps
        out.update({
            "reward": torch.zeros(self.num_envs, 1, device=self.device),
            "terminated": terminated,
            "truncated": truncated,
            "done": terminated | truncated,
        })
        return out


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi
