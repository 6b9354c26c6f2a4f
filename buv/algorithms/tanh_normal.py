"""A TanhNormal actor's reparameterised draw, without building the distribution.

TorchRL's SAC loss draws from its actor twice per update (the next state's action for the TD
target, the state's for the actor's loss), each time through ``actor.get_dist(td)`` and
``rsample_and_log_prob``: the ``ProbabilisticActor`` writes ``loc`` and ``scale`` into the
tensordict, then builds a ``TanhNormal`` (checks of its bounds, a ``Normal`` in an ``Independent``
in a ``TransformedDistribution``) for one draw. On the Fig. 4 actor and a replay batch of 128 that
costs more than the actor's layers themselves (docs/performance.md, "TorchRL's losses against their
floors").

``draw(net, observation)`` computes that draw from the network's ``loc`` and ``scale`` as plain
tensor operations: those the distribution runs (``Normal.rsample``, TorchRL's safe tanh,
``Normal.log_prob`` less the tanh's log-det-Jacobian), in the same order, so the action, its
log-probability, their gradients and the generator's position afterwards are TorchRL's bit for
bit (``tests/test_learner.py`` compares SAC's terms with ``SACLoss.forward``: a torch or torchrl
release that changes one of those formulas fails it). It stands for the distribution
``buv.models.make_actor`` gives a stochastic actor, a ``TanhNormal`` on [-1, 1] with its defaults;
``distribution_network(actor)`` is the actor's ``observation -> (loc, scale)`` network where the
actor has that distribution, and None otherwise (the caller then keeps TorchRL's draw).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch
    from torch import nn
    from torchrl.objectives import LossModule


def distribution_network(actor: nn.Module) -> nn.Module | None:
    """The ``nn.Module`` mapping the observation to ``(loc, scale)`` of ``actor``, a
    ``ProbabilisticActor`` whose distribution is ``TanhNormal(loc, scale, low=-1, high=1)``
    (no other keyword); None for any other actor."""
    import torch
    from tensordict.nn import TensorDictModule
    from torchrl.modules import ProbabilisticActor, TanhNormal

    if not isinstance(actor, ProbabilisticActor) or len(actor.module) != 2:
        return None
    params, dist = actor.module
    kwargs = dist.distribution_kwargs
    if (dist.distribution_class is not TanhNormal or set(kwargs) != {"low", "high"}
            or not isinstance(params, TensorDictModule)
            or list(params.out_keys) != ["loc", "scale"] or len(params.in_keys) != 1):
        return None
    if not (torch.all(torch.as_tensor(kwargs["low"]) == -1)
            and torch.all(torch.as_tensor(kwargs["high"]) == 1)):
        return None
    return params.module


@dataclass(frozen=True)
class LeanCalls:
    """What the terms of a loss over such an actor call instead of TorchRL's machinery: the
    actor's ``observation -> (loc, scale)`` network, where its parameters are in the loss's actor
    parameter sets, the critics' ensemble forward (``buv.algorithms.ensemble``) and the key of the
    observation both read."""

    actor: nn.Module
    actor_key: tuple[str, ...]
    critics: Callable
    observation: str


def lean_calls(loss: LossModule) -> LeanCalls | None:
    """``loss``'s calls for lean terms: its actor has the distribution ``draw`` stands for, its
    critics an ensemble forward, and both read one observation key (the critics then the action);
    else None (the terms are then the loss's ``forward``)."""
    from buv.algorithms.ensemble import ensemble_forward_of

    critics = ensemble_forward_of(loss)
    net = distribution_network(loss.actor_network)
    if net is None or critics is None:
        return None
    (observation,) = loss.actor_network.module[0].in_keys
    if list(loss.qvalue_network.in_keys) != [observation, loss.tensor_keys.action]:
        return None
    name = next(n for n, m in loss.actor_network.named_modules() if m is net)
    return LeanCalls(net, tuple(name.split(".")), critics, observation)


def standing_lean_calls(loss: LossModule) -> LeanCalls | None:
    """``lean_calls(loss)`` with the actor's network standing (``buv.algorithms.standing``),
    holding the loss's online actor parameters: the calls of a loss that draws from that one set
    (SAC's, CrossQ's)."""
    from buv.algorithms.standing import standing

    calls = lean_calls(loss)
    if calls is None:
        return None
    own = standing(calls.actor, loss.actor_network_params.get(calls.actor_key))
    return replace(calls, actor=own)


def draw(net: nn.Module, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``TanhNormal(*net(observation), low=-1, high=1).rsample_and_log_prob()``: the action
    [..., A] and its log-probability [...] (summed over the action's dims)."""
    return draw_from(*net(observation))


def draw_from(loc: torch.Tensor, scale: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``TanhNormal(loc, scale, low=-1, high=1).rsample_and_log_prob()``.

    Each line is the operation the distribution runs, in its order: ``Normal.rsample`` (one
    standard normal draw of the sample's shape), TorchRL's ``SafeTanhTransform`` (its
    ``safetanh_noeps``), ``Normal.log_prob`` at the preimage, less ``TanhTransform``'s
    ``log_abs_det_jacobian``, each summed over the event dim as ``Independent`` and
    ``rsample_and_log_prob`` sum them."""
    import torch
    from torch.nn.functional import softplus
    from torchrl.modules.distributions.utils import safetanh_noeps

    eps = torch.empty(loc.shape, dtype=loc.dtype, device=loc.device).normal_()
    preimage = loc + eps * scale
    action = safetanh_noeps(preimage)
    normal = -((preimage - loc) ** 2) / (2 * scale**2) - scale.log() - _LOG_SQRT_2PI
    jacobian = 2.0 * (_LOG2 - preimage - softplus(-2.0 * preimage))
    return action, normal.sum(-1) - jacobian.sum(-1)


_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))  # the constants as torch.distributions has them
_LOG2 = math.log(2.0)


__all__ = ["LeanCalls", "distribution_network", "draw", "draw_from", "lean_calls",
           "standing_lean_calls"]
