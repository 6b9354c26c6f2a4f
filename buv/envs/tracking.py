"""``BUVTrackingEnv``: N simulated BUVs as one batched TorchRL environment.

The env emits raw physical quantities (SI units); the MDP of section III (observation eq. 5,
reward eq. 7) is built on top by the transforms in ``buv.transforms`` -- see ``buv.make_env``.
Its own ``reward`` is always 0 (TorchRL requires one); use ``TrackingReward``.

Actions are the two fin frequencies in [-1, 1] (sign = wave direction). Values outside are
clipped; an action of the wrong shape or with NaN/inf raises ``ValueError``, and a plant state
that becomes NaN/inf raises ``NonFiniteStateError`` naming the vehicles, the step and the
plant values (configs are checked for RK4 stability up front; this guards what slips through).
An optional ``external_wrench`` entry [N, 3] (body-frame force X, Y [N] and moment N [N m]) in the input
tensordict is applied over the step (pushes; see ``buv.transforms.RandomPush``).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from functools import partial

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from buv.envs.task import TaskConfig
from buv.sim import BUVSimulator, SimConfig
from buv.sim.camera import in_view, in_view_polar
from buv.sim.dynamics import F1, F2, PSI, C, R, U, X
from buv.sim.frames import world_to_body
from buv.sim.simulator import target_body
from buv.sim.stability import RK4_REAL_LIMIT, stiffest_rates


class NonFiniteStateError(FloatingPointError):
    """The simulated plant produced NaN/inf (an unstable plant or a non-finite input)."""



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
    CANDIDATES = 8  # random starts drawn per candidate slot for the in-view rejection
    POOL = 256  # random starts are drawn in batches of max(POOL, 2 N) and handed out at resets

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
        self._pool: torch.Tensor | None = None  # random start poses not handed out yet
        self._set_seed(seed)
        dev, f32 = self.device, torch.float32
        self._p_c = torch.tensor(task.workspace_center, device=dev, dtype=f32)
        self._tol = task.tolerance
        self._fixed = torch.tensor(task.start.fixed_mm, device=dev, dtype=f32) / 1000.0
        n = num_envs
        self.step_count = torch.zeros(n, 1, dtype=torch.int64, device=dev)
        self.time_out_of_view = torch.zeros(n, 1, dtype=f32, device=dev)
        self.fin_command = torch.zeros(n, 2, dtype=f32, device=dev)
        self._false = torch.zeros(n, 1, dtype=torch.bool, device=dev)
        self._make_specs()
        self.set_post(None)

    def set_post(self, post: Callable[[dict, dict], dict] | None = None,
                 post_reset: Callable[[dict], dict] | None = None) -> None:
        """Functions of the entries that ``step_entries(prev=...)`` / ``reset_entries(post=True)``
        run right after computing them (``post(prev, entries)``, ``post_reset(entries)``:
        ``make_env``'s fused MDP transforms), so that with ``sim.compile`` the observation, the
        episode bookkeeping and they are one compiled graph per call. ``_step`` and ``_reset``
        (TorchRL's hooks) never run them."""
        c = self
        consts = dict(p_c=c._p_c, tol=c._tol, camera=c.sim_cfg.camera)
        fns = {}
        for name, step_post, reset_post in (("plain", None, None), ("post", post, post_reset)):
            step = partial(_step_outputs, check_actions=c.check_actions,
                           control_dt=c.sim_cfg.control_dt, lost_time=c.task.lost_time,
                           max_steps=c.task.max_steps, post=step_post, **consts)
            reset = partial(_reset_outputs, false=c._false, post=reset_post, **consts)
            if c.sim_cfg.compile:  # compiled at the first call
                step = torch.compile(step, dynamic=False, fullgraph=True)
                reset = torch.compile(reset, dynamic=False, fullgraph=True)
            fns[name] = (step, reset)
        self._outputs_fns = fns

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
        self._pool = None

    # --- start states -----------------------------------------------------------------------
    def _start_poses(self, idx: torch.Tensor) -> torch.Tensor:
        """[len(idx), 3] start poses for the vehicles ``idx`` being reset."""
        st = self.task.start
        m = idx.shape[0]
        if st.mode == "fixed":
            xy = self._fixed[idx % self._fixed.shape[0]]
            return torch.cat((xy, torch.full((m, 1), st.heading, device=self.device)), -1)
        # Random starts come from a pool drawn in one vectorised pass: a partial reset of a few
        # vehicles (almost every step at large N) then costs one slice, not a rejection pass.
        if self._pool is None or self._pool.shape[0] < m:
            self._pool = self._draw_starts(max(self.POOL, 2 * self.num_envs, m))
        out, self._pool = self._pool[:m], self._pool[m:]
        return out

    def _draw_starts(self, m: int) -> torch.Tensor:
        """[m, 3] random start poses whose target is in view, by rejection sampling in one pass:
        CANDIDATES draws per pose, keep the first that sees the target (a retry round only for
        the rare pose with none)."""
        st, dev = self.task.start, self.device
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
        body = world_to_body(-pose[..., 0], -pose[..., 1], pose[..., 2])
        return in_view(torch.stack(body, -1), self.sim_cfg.camera)

    # --- EnvBase hooks ----------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        return TensorDict(self.reset_entries(mask), batch_size=self.batch_size, device=self.device)

    def reset_entries(self, mask: torch.Tensor | None, post: bool = False,
                      prev: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
        """``_reset`` as a dict of entries (``mask``: the vehicles to reset, None for all), for a
        caller that builds its tensordict once; ``post``: with ``set_post``'s function run.
        ``prev`` (the running entries of a partial reset) merges them in, in the same call: the
        rows not reset are ``prev``'s, an entry only one side has is zero on the other's rows
        (TorchRL's merge of a partial reset, ``TensorDict.where(..., pad=0)``)."""
        n = self.num_envs
        if mask is None:
            mask = torch.ones(n, dtype=torch.bool, device=self.device)
        else:
            mask = mask.reshape(n)
        idx = mask.nonzero().squeeze(-1)
        pose = torch.zeros(n, 3, device=self.device)
        pose[idx] = self._start_poses(idx)
        self.sim.reset(mask, pose, self.rng)
        m = mask[:, None]
        self.step_count = self.step_count.masked_fill(m, 0)
        self.time_out_of_view = self.time_out_of_view.masked_fill(m, 0.0)
        self.fin_command = self.fin_command.masked_fill(m, 0.0)
        fn = self._outputs_fns["post" if post else "plain"][1]
        pos = self.sim.target.pos
        return fn(self.sim.state, pos, pos.T.contiguous(), self.fin_command, self.step_count,
                  self.time_out_of_view, prev, None if prev is None else mask)

    def _validate_action(self, action: torch.Tensor) -> None:
        if action.shape != (self.num_envs, 2):
            raise ValueError(
                f"action has shape {tuple(action.shape)}; expected ({self.num_envs}, 2): "
                "the two fin frequencies [f1, f2] of each vehicle")
        if not torch.isfinite(action).all():
            bad = (~torch.isfinite(action)).any(-1).nonzero().flatten().tolist()
            raise ValueError(f"action contains NaN or inf for vehicles {bad[:10]}; "
                             "fin frequencies must be finite numbers in [-1, 1]")

    def _diverged_message(self, wrench: torch.Tensor | None) -> str:
        """Which vehicles, at which step, and the plant values that make it unstable."""
        bad = (~torch.isfinite(self.sim.state)).any(0).nonzero().flatten().tolist()
        v = bad[0]
        c, s = self.sim.cfg, self.sim.coef[:, v]
        rates = stiffest_rates(c)
        worst = max(rates, key=rates.get)
        push = "" if wrench is None else f", external wrench {wrench[v].tolist()}"
        return (f"the simulated plant became NaN/inf at episode step "
                f"{int(self.step_count[v]) + 1} for vehicles {bad[:10]} (first: vehicle {v}); "
                f"this plant is unstable for RK4 at sim.physics_dt={c.physics_dt}: its fin lag is "
                f"{1 / float(s[C['inv_lag']]):.4g} s, k_f={float(s[C['kf1']]):.4g}, "
                f"k_a={c.vehicle.k_a}, damping x_u={-float(s[C['du']]):.4g} "
                f"x_uu={-float(s[C['duu']]):.4g}{push}; the stiffest nominal rate is {worst} "
                f"({rates[worst] * c.physics_dt:.3g} x physics_dt, stable up to {RK4_REAL_LIMIT})."
                " Lower sim.physics_dt or make those values less extreme")

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        out = self.step_entries(tensordict.get("action"), tensordict.get("external_wrench", None))
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def step_entries(self, action: torch.Tensor, wrench: torch.Tensor | None = None,
                     prev: dict | None = None) -> dict[str, torch.Tensor]:
        """``_step`` as a dict of entries, for a caller that builds its tensordict once; ``prev``
        (the entries of the step's input that ``set_post``'s function reads) goes to it."""
        if self.check_actions and action.shape != (self.num_envs, 2):
            self._validate_action(action)
        cmd = action.clamp(-1.0, 1.0)
        self.sim.step(cmd, wrench, self.rng)
        fn = self._outputs_fns["plain" if prev is None else "post"][0]
        pos = self.sim.target.pos
        ok, out = fn(self.sim.state, pos, pos.T.contiguous(), action, cmd, self.step_count,
                     self.time_out_of_view, {} if prev is None else prev)
        # The step's one host sync: a finite plant state and (check_actions) a finite action.
        if not bool(ok):
            if self.check_actions:
                self._validate_action(action)  # a NaN/inf action: say so
            raise NonFiniteStateError(self._diverged_message(wrench))
        self.fin_command, self.step_count = cmd, out["step_count"]
        self.time_out_of_view = out["time_out_of_view"]
        return out


def _observation(state, target_pos, target_rows, fin_command, step_count, time_out_of_view,
                 p_c, tol, camera) -> dict[str, torch.Tensor]:
    # ``target_rows``: ``target_pos`` [N, 2] copied to contiguous rows [2, N] before the call.
    # Read in place, a compiled graph falls back to scalar code for the whole observation (a
    # strided load); from rows it vectorises. Eagerly the same subtractions see the same numbers.
    pose, vel, fins, tb, seen, in_tol = observe(state, target_rows.T, p_c, tol, camera)
    return {
        "vehicle_pose": pose,
        "vehicle_velocity": vel,
        "fin_frequency": fins,
        "fin_command": fin_command,
        "target_body": tb,
        "target_world": target_pos,
        "in_view": seen,
        "in_tolerance": in_tol,
        "time_out_of_view": time_out_of_view,
        "step_count": step_count,
    }


def _step_outputs(state, target_pos, target_rows, action, cmd, step_count, time_out_of_view, prev,
                  *,
                  check_actions, p_c, tol, camera, control_dt, lost_time, max_steps, post):
    """What a step reports once the plant has moved: (finite state and action, the entries)."""
    ok = torch.isfinite(state).all()
    if check_actions:
        ok = ok & torch.isfinite(action).all()
    step_count = step_count + 1
    out = _observation(state, target_pos, target_rows, cmd, step_count, time_out_of_view, p_c,
                       tol, camera)
    out["time_out_of_view"] = time_out_of_view = (
        time_out_of_view + control_dt).masked_fill(out["in_view"], 0.0)
    terminated = time_out_of_view > lost_time + 1e-6
    truncated = step_count >= max_steps
    out.update(reward=torch.zeros(state.shape[1], 1, device=state.device),
               terminated=terminated, truncated=truncated, done=terminated | truncated)
    return ok, (out if post is None else post(prev, out))


def _reset_outputs(state, target_pos, target_rows, fin_command, step_count, time_out_of_view,
                   prev, mask, *, p_c, tol, camera, false, post):
    """What a reset reports once the plant is reset: the entries, merged into ``prev``'s rows
    that ``mask`` [N] does not reset when ``prev`` is given (``reset_entries``)."""
    out = _observation(state, target_pos, target_rows, fin_command, step_count,
                       time_out_of_view, p_c, tol, camera)
    out.update(done=false.clone(), terminated=false.clone(), truncated=false.clone())
    out = out if post is None else post(out)
    return out if prev is None else merge_rows(mask, out, prev)


def merge_rows(reset: torch.Tensor, new: dict[str, torch.Tensor],
               old: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """``new``'s rows where ``reset`` [*batch] holds, ``old``'s elsewhere, entry by entry (``old``'s
    keys first); an entry only one side has is zero on the other side's rows: TorchRL's merge of a
    partial reset (``TensorDict.where(~reset, other=new, pad=0)``). The condition is materialised
    once per trailing shape: broadcast along an entry's last dim (an [N, 3] pose), eager
    ``torch.where`` falls off its vectorised loop."""
    nd, conds, out = reset.ndim, {}, {}

    def cond(like: torch.Tensor) -> torch.Tensor:
        trail = tuple(like.shape[nd:])
        if trail not in conds:
            c = reset.reshape(*reset.shape, *(1,) * len(trail))
            conds[trail] = c.expand(like.shape).contiguous() if any(d != 1 for d in trail) else c
        return conds[trail]

    for key in {**old, **new}:
        n, o = new.get(key), old.get(key)
        out[key] = (o.masked_fill(cond(o), 0) if n is None else
                    n.masked_fill(~cond(n), 0) if o is None else torch.where(cond(o), n, o))
    return out


def observe(state: torch.Tensor, target_pos: torch.Tensor, p_c: torch.Tensor, tol: float,
            camera) -> tuple[torch.Tensor, ...]:
    """What the env reports of the simulator ``state`` [8, N] and the targets at ``target_pos``
    [N, 2]: vehicle pose, velocity and fin frequencies [N, 3|3|2], the target in the body frame
    [N, 3], whether the camera sees it and whether it is within ``tol`` [m] of ``p_c`` [N, 1]."""
    tb = target_body(state, target_pos)
    seen = in_view_polar(torch.hypot(tb[:, 0], tb[:, 1]), tb[:, 2], camera)[:, None]
    in_tol = (tb[:, :2] - p_c).norm(dim=-1, keepdim=True) < tol
    return (state[X:PSI + 1].T.contiguous(), state[U:R + 1].T.contiguous(),
            state[F1:F2 + 1].T.contiguous(), tb, seen, in_tol)

