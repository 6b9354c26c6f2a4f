"""``buv-export <run dir or .pt> format=onnx|torchscript``: a trained policy as one self-contained
graph that an embedded computer runs on what the vehicle measures.

    buv-export runs/2025-01-01/12-00-00                       # ONNX, <run dir>/export/policy.onnx
    buv-export runs/.../checkpoints/last.pt format=torchscript gompertz=true out=deploy/policy.pt

The graph's input is the sensor reading, ``sensor`` [batch, 4]: the target's position in the body
frame x_o, y_o [m] (x forward, y starboard, from the stereo camera) and the vehicle's surge speed
u [m/s] and yaw rate r [rad/s] (clockwise positive). Inside it: the bearing atan2(y_o, x_o), the
observation of eq. 5 (``buv.transforms.state.tracking_state``, with the run's workspace centre,
tolerance and scales), the actor of Fig. 4a (deterministic; SAC: tanh of its mean), the env's
clip to [-1, 1] and, with ``gompertz=true``, the shaping of eq. 21. Its output, ``fins``
[batch, 2], is the normalised frequencies [f_1 (left), f_2 (right)] in [-1, 1], one command per
control period. A JSON beside it (``policy.json``) gives that layout with units, the control
period, the constants in the graph and the run's whole config. The graph has no error path: a
NaN/inf in the sensor reading gives NaN fins, so the caller checks the reading first
(``examples/deploy.py`` refuses one; ``policy.json``: ``input.finite``).

A policy whose observation has a history or the previous command (``env.observation.history`` > 1
or ``.previous_action``, e.g. ``experiment=robust``) keeps that memory outside the graph, so the
graph stays a pure function: it takes two more inputs, ``memory`` [batch, M] (what it returned
last, the last observation and fin command) and ``first`` [batch, 1] (1 on an episode's first
step, when ``memory`` is ignored, else 0), and returns ``memory_out`` [batch, M] beside ``fins``.
The controller feeds ``memory_out`` back as the next ``memory`` (``examples/deploy.py``);
``policy.json`` gives M and the inputs.

A policy trained with a residual action space (``env.residual.enabled``, e.g.
``experiment=residual``) is a correction to the PID of eq. 17 running beside it, so the graph holds
that PID too, with the run's gains (``env.residual.pid``): fins = clip(PID + scale x the network's
output, -1, 1), the correction added to the PID's sums before their clip where the run did
(``env.residual.before_clip``), as the env executed it in training. The PID's integrals and
previous errors are memory as well: ``memory`` = [the last observation, the last fins, the PID's
state], zeroed by ``first`` as the env zeroes them at a reset.

Keys: ``format`` (onnx | torchscript), ``gompertz`` (auto = as the run trained | true | false),
``checkpoint_name`` (best | last, for a run dir), ``out`` (the policy file; the JSON goes beside).
ONNX needs the ``[export]`` extra (onnx, onnxruntime, onnxscript).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
import warnings
from pathlib import Path

import torch
from torch import nn

from buv.control.pid import PIDSupervisor, make_pid
from buv.transforms.config import ResidualConfig
from buv.transforms.residual import residual_command
from buv.transforms.shaping import ShapingConfig, gompertz
from buv.transforms.state import STATE_SIZE, stack_frames, tracking_state

log = logging.getLogger("buv.export")

FORMATS = ("onnx", "torchscript")
SUFFIX = {"onnx": ".onnx", "torchscript": ".pt"}
SENSOR = [("x_o", "m", "target position ahead of the vehicle (body frame, x forward)"),
          ("y_o", "m", "target position to starboard (body frame, y starboard)"),
          ("u", "m/s", "surge speed (body frame)"),
          ("r", "rad/s", "yaw rate, positive clockwise seen from above")]
FINS = [("f_1", "1", "left fin frequency, normalised to [-1, 1] (sign: thrust direction)"),
        ("f_2", "1", "right fin frequency, normalised to [-1, 1]")]
OPSET = 18


class ExportError(ValueError):
    """An export argument that is not allowed (the message names it)."""


class SensorPolicy(nn.Module):
    """sensor [..., 4] = (x_o, y_o, u, r) -> fins [..., 2], everything between inside; with a
    history, the previous command or a residual PID, ``(sensor, memory, first) -> (fins,
    memory_out)`` (see the module docstring): ``memory`` = [the last observation, the last fins,
    the PID's state (residual only)]."""

    def __init__(self, net: nn.Module, stochastic: bool, workspace_center, tolerance: float,
                 scale, shaping: ShapingConfig | None, history: int = 1,
                 previous_action: bool = False, residual: ResidualConfig | None = None,
                 pid: PIDSupervisor | None = None):
        super().__init__()
        self.net, self.stochastic = net, bool(stochastic)
        self.register_buffer("p_c", torch.tensor(workspace_center, dtype=torch.float32))
        self.register_buffer("inv_scale", 1.0 / torch.tensor(scale, dtype=torch.float32))
        self.tolerance = float(tolerance)
        self.shaping = shaping
        self.history, self.previous_action = int(history), bool(previous_action)
        self.obs_size = (STATE_SIZE + 2 * self.previous_action) * self.history
        if (residual is None) != (pid is None):
            raise ValueError("a residual policy needs its run's env.residual and the PID it runs "
                             "(make_pid of env.residual.pid), both or neither")
        self.pid = pid  # the env's ResidualPID: the same gains, period and workspace centre
        self.residual_scale = 0.0 if residual is None else float(residual.scale)
        self.before_clip = residual is not None and bool(residual.before_clip)

    @property
    def stacked(self) -> bool:
        """The observation holds more than the current frame of eq. 5."""
        return self.history > 1 or self.previous_action

    @property
    def stateful(self) -> bool:
        return self.stacked or self.pid is not None

    @property
    def pid_state_size(self) -> int:
        return 0 if self.pid is None else self.pid.state_dim

    @property
    def memory_size(self) -> int:
        return self.obs_size + 2 + self.pid_state_size if self.stateful else 0

    def forward(self, sensor: torch.Tensor, memory: torch.Tensor | None = None,
                first: torch.Tensor | None = None):
        x, y = sensor[..., 0:1], sensor[..., 1:2]
        target_body = torch.cat((x, y, torch.atan2(y, x)), -1)
        velocity = torch.cat((sensor[..., 2:3], torch.zeros_like(x), sensor[..., 3:4]), -1)
        frame = tracking_state(target_body, velocity, self.p_c, self.inv_scale, self.tolerance)
        if self.stateful:
            fresh = first > 0.5  # an episode's first step: no last observation, fins at rest
        if self.stacked:
            last_obs = memory[..., :self.obs_size]
            last = memory[..., self.obs_size:self.obs_size + 2]
            last_fins = torch.where(fresh, torch.zeros_like(last), last)
            if self.previous_action:
                frame = torch.cat((frame, last_fins), -1)
            obs = torch.where(fresh, stack_frames(frame, None, self.history),
                              stack_frames(frame, last_obs, self.history))
        else:
            obs = frame
        out = self.net(obs)
        fins = torch.tanh(out[..., :2]) if self.stochastic else out  # SAC: the TanhNormal's mode
        if self.pid is not None:  # the env's ResidualPID: the PID plus the scaled correction
            kept = memory[..., self.obs_size + 2:]
            pid_state = torch.where(fresh, torch.zeros_like(kept), kept)
            fins, pid_state = residual_command(self.pid, target_body, pid_state,
                                               self.residual_scale * fins, self.before_clip)
        else:
            fins = fins.clamp(-1.0, 1.0)  # what the env executes
        if self.shaping is not None:
            c = self.shaping
            fins = gompertz(fins, c.k, c.a, c.b, c.quantum)
        if self.stateful:
            if not self.stacked:  # memory keeps its layout: [observation, fins, PID state]
                obs = torch.zeros_like(memory[..., :self.obs_size])
            kept = (obs, fins) + ((pid_state,) if self.pid is not None else ())
            return fins, torch.cat(kept, -1)
        return fins


def sensor_policy(policy, gompertz_shaping: bool) -> SensorPolicy:
    """The ``SensorPolicy`` of a ``buv.load_policy`` result, with the run's env constants."""
    from torchrl.modules import ProbabilisticActor

    from buv.envs.factory import mdp_transforms
    from buv.transforms import TrackingState

    cfg = policy.config
    stochastic = isinstance(policy.actor, ProbabilisticActor)  # trunk -> (loc, scale) -> TanhNormal
    net = policy.actor.module[0].module[0] if stochastic else policy.actor.module
    (state,) = [t for t in mdp_transforms(cfg.env) if isinstance(t, TrackingState)]
    obs = cfg.env.observation
    residual = cfg.env.residual if cfg.env.residual.enabled else None
    pid = None if residual is None else make_pid(residual.pid, cfg.env.sim, cfg.env.task)
    return SensorPolicy(net, stochastic, state.p_c.tolist(), state.tolerance, obs.scale,
                        cfg.env.shaping if gompertz_shaping else None, obs.history,
                        obs.previous_action, residual, pid).eval()


def export_policy(checkpoint: str | Path, fmt: str = "onnx", gompertz_shaping: str | bool = "auto",
                  out: str | Path | None = None, checkpoint_name: str = "best") -> dict:
    """Write the policy file and its JSON; returns the JSON's content (with ``file``, ``json``)."""
    from buv.config import to_container
    from buv.load import load_policy

    if fmt not in FORMATS:
        raise ExportError(f"format={fmt!r} is not allowed: format must be one of {FORMATS}")
    if gompertz_shaping not in ("auto", True, False):
        raise ExportError(f"gompertz={gompertz_shaping!r} is not allowed: gompertz must be "
                          "auto (as the run trained), true or false")
    policy = load_policy(checkpoint, deterministic=True, name=checkpoint_name)
    cfg = policy.config
    shaped = cfg.env.shaping.gompertz if gompertz_shaping == "auto" else gompertz_shaping
    module = sensor_policy(policy, shaped)
    out = (Path(policy.info["run_dir"]) / "export" / f"policy{SUFFIX[fmt]}" if out is None
           else Path(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    example: tuple = (torch.tensor([[0.4, 0.0, 0.0, 0.0], [0.8, 0.2, 0.05, -0.1]]),)
    names, outputs = ["sensor"], ["fins"]
    if module.stateful:
        example += (torch.zeros(2, module.memory_size), torch.tensor([[1.0], [0.0]]))
        names, outputs = ["sensor", "memory", "first"], ["fins", "memory_out"]
    tmp = out.with_name(out.name + ".tmp")
    logging.getLogger("torch.onnx").setLevel(logging.ERROR)  # "torchvision is not installed" x4
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # torch.jit's deprecation notice
        if fmt == "onnx":
            batch = torch.export.Dim("batch")
            torch.onnx.export(module, example, str(tmp), input_names=names,
                              output_names=outputs, opset_version=OPSET, dynamo=True,
                              dynamic_shapes={n: {0: batch} for n in names},
                              external_data=False, verbose=False)
        else:
            torch.jit.trace(module, example).save(str(tmp))
    tmp.replace(out)  # no half-written policy file
    meta = {
        "format": fmt, "file": out.name,
        "input": {"name": "sensor", "shape": ["batch", 4], "dtype": "float32",
                  "finite": "required: a NaN or inf in a reading gives NaN fins",
                  "layout": [dict(zip(("name", "unit", "meaning"), s, strict=True)) for s in SENSOR]},
        "output": {"name": "fins", "shape": ["batch", 2], "dtype": "float32",
                   "layout": [dict(zip(("name", "unit", "meaning"), f, strict=True)) for f in FINS]},
        "memory": ({"inputs": {"memory": ["batch", module.memory_size], "first": ["batch", 1]},
                    "output": {"memory_out": ["batch", module.memory_size]},
                    "meaning": "feed memory_out back as the next call's memory; first = 1 on an "
                               "episode's first step (memory ignored), else 0",
                    "layout": {"observation": module.obs_size, "fins": 2,
                               "pid_state": module.pid_state_size},
                    "history": module.history, "previous_action": module.previous_action}
                   if module.stateful else None),
        "control_period_s": cfg.env.sim.control_dt,
        "in_graph": {"observation": "eq. 5 (bearing, D flag, scaled errors)"
                                    + (", the last fins" if module.previous_action else "")
                                    + (f", {module.history} frames" if module.history > 1 else ""),
                     "workspace_center_m": [round(v, 6) for v in module.p_c.tolist()],
                     "tolerance_m": module.tolerance,
                     "observation_scale": list(cfg.env.observation.scale),
                     "actor": f"Fig. 4a, {cfg.algo.name}" + (" (tanh of the mean)"
                                                             if module.stochastic else ""),
                     "residual": ({"pid": "eq. 17", "gains": dataclasses.asdict(cfg.env.residual.pid),
                                   "scale": module.residual_scale,
                                   "before_clip": module.before_clip,
                                   "fins": "clip(PID + scale * actor, -1, 1)"}
                                  if module.pid is not None else None),
                     "clip": [-1.0, 1.0],
                     "gompertz": ({"k": cfg.env.shaping.k, "a": cfg.env.shaping.a,
                                   "b": cfg.env.shaping.b, "quantum": cfg.env.shaping.quantum}
                                  if shaped else None)},
        "source": {k: policy.info.get(k) for k in ("checkpoint", "run_dir", "algo", "seed", "frames")},
        "config": to_container(cfg),
    }
    meta_file = out.with_suffix(".json")
    meta_file.write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return {**meta, "file": str(out), "json": str(meta_file)}


def _parse(argv: list[str]) -> dict:
    keys = {"format": "onnx", "gompertz": "auto", "out": None, "checkpoint_name": "best"}
    paths, given = [], {}
    for a in argv:
        if "=" not in a:
            paths.append(a)
            continue
        k, v = a.split("=", 1)
        if k not in keys:
            raise ExportError(f"{k}={v!r}: unknown key; keys are {sorted(keys)}")
        given[k] = v
    if len(paths) != 1:
        raise ExportError("give one run dir or .pt file, then key=value pairs "
                          f"({', '.join(sorted(keys))}); got {paths or 'none'}")
    args = {**keys, **given, "checkpoint": paths[0]}
    g = str(args["gompertz"]).lower()
    args["gompertz"] = {"true": True, "false": False}.get(g, g)
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    torch.set_num_threads(1)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")  # quiet exporter internals
    log.setLevel(logging.INFO)
    from buv.load import PolicyLoadError

    try:
        a = _parse(argv)
        meta = export_policy(a["checkpoint"], a["format"], a["gompertz"], a["out"],
                             a["checkpoint_name"])
    except (ExportError, PolicyLoadError) as err:
        print(f"export error: {err}", file=sys.stderr)
        return 2
    log.info("wrote %s and %s (input %s [m, m, m/s, rad/s] -> fins [f_1, f_2], every %g s%s)",
             meta["file"], meta["json"], meta["input"]["name"], meta["control_period_s"],
             ", Gompertz shaping inside" if meta["in_graph"]["gompertz"] else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
