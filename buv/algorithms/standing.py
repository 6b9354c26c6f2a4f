"""A TorchRL loss's parameter sets as standing modules: calls without the parameter swap.

TorchRL's losses keep each network's parameters apart from its module (``actor_network_params``,
the target copies, a detached copy) and put a set into the module around every call:
``with params.to_module(module): module(td)``. Entering and leaving that block walks every
submodule twice, which on the Fig. 4 networks costs about as much as a layer's arithmetic; DDPG's
loss does it four times per update (docs/performance.md, "TorchRL's losses against their floors").

``standing(module, params)`` is a copy of ``module`` that holds ``params``' tensors themselves
(the same tensor objects, not copies): calling it computes what the ``with`` block computes, with
nothing swapped. Because the tensors are shared, everything that changes the set in place reaches
the copy: the optimizers' steps, the target updates (``lerp_``) and ``load_state_dict`` (which
copies into the existing tensors). The copy is not a submodule of the loss, so it adds nothing
to the loss's parameters or state dict.
"""

from __future__ import annotations

import copy
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from torch import nn
    from torchrl.objectives import LossModule

T = TypeVar("T")
_MADE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # loss -> {make: its result}


def standing(module: nn.Module, params: TensorDictBase) -> nn.Module:
    """A copy of ``module`` whose every parameter and buffer is the tensor of ``params`` at the
    same key (``TensorDict.from_module``'s layout: one nested key per submodule). Raises if the
    two do not match key for key, so a copy never silently keeps a tensor of its own."""
    # Not ``params.to_module(out, return_swap=False)``: that wraps each tensor in a new trainable
    # Parameter over the same storage, so a target copy would build a graph and keep its own
    # objects. Here each slot gets the set's tensor object, as to_module's swap puts it there.
    out = copy.deepcopy(module)
    own = {name for name, _ in out.named_parameters()} | {name for name, _ in out.named_buffers()}
    given = set()
    for key, tensor in params.items(include_nested=True, leaves_only=True):
        *path, name = key if isinstance(key, tuple) else (key,)
        dotted = ".".join((*path, name))
        if dotted not in own:
            raise KeyError(f"{dotted} is in the parameter set but not in the module")
        sub = out.get_submodule(".".join(path))
        (sub._parameters if name in sub._parameters else sub._buffers)[name] = tensor
        given.add(dotted)
    if given != own:
        raise KeyError(f"the parameter set lacks {sorted(own - given)} of the module")
    return out


def plain_network(module: nn.Module, in_keys: list, out_keys: list) -> nn.Module | None:
    """The network of ``module`` where ``module`` is a ``TensorDictModule`` that only calls it,
    reading ``in_keys`` and writing ``out_keys`` (no hook, e.g. a safe module's projection onto
    its spec; ``forward`` not overridden; the network not itself a tensordict module): then
    ``module(td)`` writes ``network(*(td[k] for k in in_keys))``, and terms can call the network on
    tensors. None for any other module."""
    from tensordict.nn import TensorDictModule, TensorDictModuleBase

    if (not isinstance(module, TensorDictModule)
            or type(module).forward is not TensorDictModule.forward
            or module._forward_hooks or module._forward_pre_hooks
            or isinstance(module.module, TensorDictModuleBase)
            or list(module.in_keys) != list(in_keys) or list(module.out_keys) != list(out_keys)):
        return None
    return module.module


def standing_network(module: nn.Module, params: TensorDictBase) -> nn.Module:
    """``standing`` of the network of ``module`` (a ``TensorDictModule``, whose parameter set
    ``params`` holds the network's under ``module``)."""
    return standing(module.module, params.get("module"))


def made_once(loss: LossModule, make: Callable[[LossModule], T]) -> T:
    """``make(loss)`` (a loss's standing modules), made at the first call for that loss -- its first
    update, after the target updater exists -- and kept while the loss lives."""
    made = _MADE.setdefault(loss, {})
    if make not in made:
        made[make] = make(loss)
    return made[make]


__all__ = ["made_once", "plain_network", "standing", "standing_network"]
