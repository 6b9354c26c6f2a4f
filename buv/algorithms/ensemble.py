"""The critic ensemble of TorchRL's TD3, SAC and REDQ losses, called as one batched forward.

Those losses evaluate their critics through the callers their ``_make_vmap`` caches:
``torch.vmap`` over a functional call that swaps each stacked parameter set into the module, calls
it and swaps it back (``torchrl.objectives.utils._vmap_func``). On a replay batch of 128 that
machinery costs more than the critics' arithmetic: TD3 pays it twice per update, SAC three times
(docs/performance.md, "TorchRL's losses against their floors"). Where the critic network offers
``ensemble_forward(params, *inputs)`` (the same function for stacked parameter sets, as
``buv.models.FusionCritic`` does), ``batch_critic_calls`` puts a caller of it in their place: the
same arithmetic, bit for bit the values and gradients of vmap (``tests/test_learner.py`` compares
every parameter after updates against the vmapped loss). Everything else of the loss -- its
targets, its ensemble's parameters, its detached copies, its reductions -- stays TorchRL's.

A batch-normalised critic (CrossQ's) is called so too: its ``ensemble_forward`` runs each batch
norm as vmap's batch rule does, and moves the stacked running statistics in place. A critic without
``ensemble_forward`` (or one that declines, ``supports_ensemble_forward`` False) keeps TorchRL's
vmap; so does a call whose batch is not the shape the caller was made for.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from torchrl.objectives import LossModule

# The cached vmapped critic callers of torchrl 0.15's losses and the batch dims of the
# tensordict each is called with: "00" maps over the tensordict's leading (ensemble) dim, "N0"
# gives every parameter set the same batch.
CALLERS = {"_vmap_qvalue_network00": 2,  # TD3, REDQ: a [E, B] tensordict
           "_vmap_qnetworkN0": 1}  # SAC, CrossQ: a [B] tensordict


def batch_critic_calls(loss: LossModule) -> None:
    """Replaces ``loss``'s vmapped critic callers by calls of the critic's ``ensemble_forward``,
    where the critic has one (else the loss is untouched)."""
    forward = ensemble_forward_of(loss)
    if forward is None:
        return
    critic = loss.qvalue_network
    for name, batch_dims in CALLERS.items():
        vmapped = getattr(loss, name, None)
        if vmapped is not None:
            setattr(loss, name, _caller(forward, critic.in_keys, critic.out_keys[0], batch_dims,
                                        vmapped))


def ensemble_forward_of(loss: LossModule) -> Callable | None:
    """The ensemble forward of ``loss``'s critic network, ``(params["module"], *in_keys' tensors)
    -> [E, B, 1]``, where the critic has one that applies; else None."""
    net = getattr(getattr(loss, "qvalue_network", None), "module", None)
    if net is None or not getattr(net, "supports_ensemble_forward", False):
        return None
    return net.ensemble_forward


def _caller(forward: Callable, in_keys, out_key, batch_dims: int, vmapped: Callable) -> Callable:
    """``(td, params) -> td`` as the vmapped caller: ``out_key`` of batch [E, B] from the stacked
    ``params`` (their ``module`` entry: the ``TensorDictModule``'s network)."""
    from tensordict import TensorDict

    def call(td: TensorDictBase, params: TensorDictBase) -> TensorDictBase:
        if td.batch_dims != batch_dims:
            return vmapped(td, params)
        value = forward(params.get("module"), *(td.get(k) for k in in_keys))
        return TensorDict({out_key: value}, batch_size=value.shape[:-1], device=td.device)

    return call


__all__ = ["CALLERS", "batch_critic_calls", "ensemble_forward_of"]
