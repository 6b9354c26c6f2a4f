"""``TrackingMetrics``: per-episode success bookkeeping (the paper's "control steps")."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import Transform

from buv.transforms._common import reset_mask

KEYS = ("reached", "steps_to_reach", "steps_in_tolerance")


class TrackingMetrics(Transform):
    """Writes ``reached`` (the target has entered tolerance this episode), ``steps_to_reach`` (the
    step at which it first did: Table II's control steps; -1 before) and ``steps_in_tolerance``
    (steps in tolerance since then: hold fraction = steps_in_tolerance / (step_count - steps_to_reach + 1)).
    State lives in the tensordict, so partial resets need no bookkeeping here."""

    def __init__(self):
        super().__init__(in_keys=["in_tolerance", "step_count"], out_keys=list(KEYS))

    # The transform on plain mappings of tensors (see ``TrackingReward.mdp_step``): ``_step`` and
    # ``_reset`` apply these, and ``buv.make_env``'s fused step calls them on dicts.
    mdp_prev_keys: tuple[str, ...] = KEYS

    def mdp_step(self, prev, nxt) -> dict[str, torch.Tensor]:
        """The entries this transform adds to the step's output ``nxt`` (``prev``: the step's input)."""
        in_tol = nxt.get("in_tolerance")
        count = nxt.get("step_count")
        reached_before = prev.get("reached")
        first = in_tol & ~reached_before
        return {
            "reached": reached_before | in_tol,
            "steps_to_reach": torch.where(first, count, prev.get("steps_to_reach")),
            "steps_in_tolerance": prev.get("steps_in_tolerance") + in_tol.long(),
        }

    def mdp_reset(self, nxt) -> dict[str, torch.Tensor]:
        """The entries of a fresh episode for every row of a reset's output ``nxt`` (the reset's
        merge keeps the rows that were not reset)."""
        in_tol = nxt.get("in_tolerance")
        return {
            "reached": in_tol.clone(),
            "steps_to_reach": torch.where(in_tol, 0, -1).long(),
            "steps_in_tolerance": in_tol.long(),
        }

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict.update(self.mdp_step(tensordict, next_tensordict))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        in_tol = tensordict_reset.get("in_tolerance")
        mask = reset_mask(tensordict, tensordict_reset.batch_size, in_tol.device)[:, None]
        prev = {k: tensordict.get(k, None) if tensordict is not None else None for k in KEYS}
        fresh = self.mdp_reset(tensordict_reset)
        for k in KEYS:
            v = fresh[k] if prev[k] is None else torch.where(mask, fresh[k], prev[k])
            tensordict_reset.set(k, v)
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        shape, dev = (*observation_spec.shape, 1), observation_spec.device
        observation_spec["reached"] = Bounded(0, 1, shape=shape, dtype=torch.bool, device=dev)
        observation_spec["steps_to_reach"] = Unbounded(shape=shape, dtype=torch.int64, device=dev)
        observation_spec["steps_in_tolerance"] = Unbounded(shape=shape, dtype=torch.int64, device=dev)
        return observation_spec
