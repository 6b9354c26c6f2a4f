"""The loop an embedded computer runs with an exported policy (``buv-export ... format=onnx``):
read the sensors, run the graph, command the fins, once per control period. numpy and
onnxruntime only (no torch, no buv):

    python examples/deploy.py runs/<date>/<time>/export/policy.onnx --demo 8

``policy.json`` beside the ``.onnx`` says what goes in and out: ``sensor`` = [x_o, y_o, u, r]
(target position in the body frame [m] from the stereo camera, surge speed [m/s], yaw rate
[rad/s]) and ``fins`` = [f_1, f_2] (normalised left/right fin frequencies in [-1, 1]), and the
control period. A policy with memory (a history of observations or the previous command, e.g.
``experiment=robust``; the PID's integrals of a residual policy, ``experiment=residual``) also takes ``memory`` and ``first`` and returns ``memory_out``:
``Policy`` keeps it between calls and ``reset()`` starts a new episode. On the vehicle,
``read_sensors`` and ``command_fins`` are the board's drivers;
``--demo`` feeds a fixed reading (a target 0.8 m ahead, 0.2 m to starboard, at rest) instead.

The graph turns a NaN/inf reading into NaN fins, so ``Policy`` refuses one (``ValueError``)
before running it: what the fins do then (hold, stop) is the board's decision, not the policy's.
A missing or unreadable ``.onnx`` / ``.json`` is a ``DeployError`` naming the file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import onnxruntime as ort


class DeployError(ValueError):
    """An exported policy that cannot be loaded (the message names the file and why)."""


class Policy:
    """One exported policy: ``policy(sensor)`` with ``sensor`` = [x_o, y_o, u, r] -> [f_1, f_2]."""

    def __init__(self, onnx_file: str | Path):
        onnx_file = Path(onnx_file)
        meta_file = onnx_file.with_suffix(".json")
        if not onnx_file.is_file():
            raise DeployError(f"{onnx_file}: no such file (write one with: buv-export <run dir> "
                              "format=onnx)")
        if not meta_file.is_file():
            raise DeployError(f"{meta_file} is missing: buv-export writes it beside {onnx_file.name}"
                              " (the sensor layout and the control period)")
        try:
            self.meta = json.loads(meta_file.read_text())
            self.input = self.meta["input"]["name"]
            self.period = float(self.meta["control_period_s"])
            mem = self.meta.get("memory")
            memory_size = None if mem is None else int(mem["inputs"]["memory"][1])
        except (ValueError, KeyError, TypeError, IndexError) as err:
            raise DeployError(f"{meta_file} is not the policy.json of buv-export "
                              f"({type(err).__name__}: {err})") from err
        try:
            self.session = ort.InferenceSession(str(onnx_file), providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime raises its own types for garbage / truncated files
            first = (str(err).strip().splitlines() or [""])[0][:200]
            raise DeployError(f"{onnx_file} is not a readable ONNX model ({type(err).__name__}: "
                              f"{first})") from err
        self.memory = None if memory_size is None else np.zeros((1, memory_size), np.float32)
        self.first = True

    def reset(self) -> None:
        """A new episode: the next call ignores the memory of the last one."""
        self.first = True

    def __call__(self, sensor) -> np.ndarray:
        x = np.asarray(sensor, dtype=np.float32)
        if x.size != 4:
            raise ValueError(f"sensor reading of shape {x.shape} is not allowed: it must be the 4 "
                             "values [x_o, y_o, u, r]")
        if not np.isfinite(x).all():
            raise ValueError(f"sensor reading {np.asarray(sensor, float).reshape(4).tolist()} is "
                             "not allowed: it must be finite (a NaN or inf gives NaN fins)")
        x = x.reshape(1, 4)
        if self.memory is None:
            return self.session.run(None, {self.input: x})[0][0]
        first = np.array([[1.0 if self.first else 0.0]], dtype=np.float32)
        fins, self.memory = self.session.run(None, {self.input: x, "memory": self.memory,
                                                    "first": first})
        self.first = False
        return fins[0]


def control_loop(policy: Policy, read_sensors: Callable[[], np.ndarray],
                 command_fins: Callable[[np.ndarray], None], steps: int | None = None,
                 realtime: bool = True) -> int:
    """Every control period: read, decide, command. A deadline clock, so a slow step is made up
    for by the next sleep, not accumulated. Returns the steps run."""
    deadline, n = time.monotonic(), 0
    while steps is None or n < steps:
        command_fins(policy(read_sensors()))
        n += 1
        deadline += policy.period
        if realtime:
            time.sleep(max(0.0, deadline - time.monotonic()))
    return n


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("policy", help="the exported policy.onnx (its policy.json beside it)")
    p.add_argument("--demo", type=int, default=8, help="control steps with a fixed reading")
    p.add_argument("--no-realtime", action="store_true", help="do not wait for the control period")
    a = p.parse_args(argv)
    try:
        policy = Policy(a.policy)
    except DeployError as err:
        print(f"deploy error: {err}", file=sys.stderr)
        return 2
    reading = np.array([0.8, 0.2, 0.0, 0.0], dtype=np.float32)
    layout = [f"{c['name']} [{c['unit']}]" for c in policy.meta["input"]["layout"]]
    print(f"sensor {layout} every {policy.period} s")
    control_loop(policy, lambda: reading, lambda f: print(f"fins f_1={f[0]:+.3f} f_2={f[1]:+.3f}"),
                 steps=a.demo, realtime=not a.no_realtime)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
