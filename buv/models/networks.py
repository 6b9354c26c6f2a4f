"""The networks of Fig. 4, as plain ``nn.Module``s (no TensorDict, no RL).

Actor (Fig. 4a): ``s [6] -> 200 ReLU6 -> 200 ReLU6 -> 10 ReLU -> 2``, squashed to [-1, 1] by tanh
(the paper's output "activation is [-1, 1]"). Critic (Fig. 4b): the state and the action each go
through their own linear layer (hidden layers 0 and 1, 200 units), are summed and activated by
ReLU6, then ``200 ReLU6 -> 10 ReLU -> 1`` linear. The 10-unit bottleneck and ReLU6 are the paper's
choice; we keep them exactly so that the architecture is not one of the differences between our
results and theirs. Initialisation is PyTorch's default (the paper does not give one); an option,
``zero_output_layer``, zeroes the actor's output layer (ours).

The critic also evaluates itself under stacked parameter sets (``FusionCritic.ensemble_forward``),
the arithmetic ``torch.vmap`` of ``forward`` does, without vmap's per-call machinery: an ensemble
of critics is one call (ours; ``buv.algorithms.ensemble`` says who calls it). With batch norm too:
each ``BatchNorm1d`` then normalises every set's features side by side and updates the stacked
running statistics in place, as vmap's batch rule for batch norm does.

Ours, an option: the critic with ``BatchNorm1d`` on each hidden layer's pre-activation (the fused
embedding and each hidden layer of the head), for algorithms that replace target networks by batch
statistics. Off, the critic is exactly Fig. 4b.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from torch import nn

if TYPE_CHECKING:
    from tensordict import TensorDictBase


def mlp(in_dim: int, hidden: Sequence[int], activations: Sequence[type[nn.Module]],
        out_dim: int | None = None, batch_norm_momentum: float | None = None) -> nn.Sequential:
    """``Linear -> activation`` for each hidden width (``Linear -> BatchNorm1d -> activation``
    with a ``batch_norm_momentum``), then an optional linear output layer."""
    if len(hidden) != len(activations):
        raise ValueError(f"{len(hidden)} hidden widths but {len(activations)} activations")
    layers: list[nn.Module] = []
    d = in_dim
    for width, act in zip(hidden, activations, strict=True):
        layers.append(nn.Linear(d, width))
        if batch_norm_momentum is not None:
            layers.append(nn.BatchNorm1d(width, momentum=batch_norm_momentum))
        layers.append(act())
        d = width
    if out_dim is not None:
        layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


def trunk_activations(n: int) -> list[type[nn.Module]]:
    """Fig. 4a's activations for ``n`` hidden layers: ReLU6 on all but the last, ReLU on the last
    (200 ReLU6, 200 ReLU6, 10 ReLU)."""
    return [nn.ReLU6] * (n - 1) + [nn.ReLU] if n else []


class FusionCritic(nn.Module):
    """Q(s, a) of Fig. 4b: separate linear embeddings of s and a, summed, then an MLP.

    Summing (rather than concatenating) the two 200-unit embeddings is how the paper injects the
    action; it is equivalent to one linear layer on ``[s, a]`` with a shared bias split in two, so
    it costs nothing and keeps the layer count of the figure.

    ``batch_norm_momentum`` (None = off, Fig. 4b exactly) adds ``BatchNorm1d`` before each hidden
    activation. Batch statistics need a batch: the input is flattened to [-1, features].
    """

    def __init__(self, obs_dim: int, action_dim: int, embed_dim: int,
                 hidden: Sequence[int], batch_norm_momentum: float | None = None):
        super().__init__()
        self.state_embed = nn.Linear(obs_dim, embed_dim)  # hidden layer 0 (s -> 200)
        self.action_embed = nn.Linear(action_dim, embed_dim)  # hidden layer 1 (a -> 200)
        self.fuse_norm = (nn.Identity() if batch_norm_momentum is None
                          else nn.BatchNorm1d(embed_dim, momentum=batch_norm_momentum))
        self.fuse_act = nn.ReLU6()  # activation of the sum
        # hidden layers 2 (200 ReLU6) and 3 (10 ReLU), then the linear output (1)
        self.head = mlp(embed_dim, hidden, trunk_activations(len(hidden)), out_dim=1,
                        batch_norm_momentum=batch_norm_momentum)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        fused = self.state_embed(observation) + self.action_embed(action)
        if isinstance(self.fuse_norm, nn.Identity):
            return self.head(self.fuse_act(fused))
        lead = fused.shape[:-1]
        out = self.head(self.fuse_act(self.fuse_norm(fused.reshape(-1, fused.shape[-1]))))
        return out.reshape(*lead, 1)

    @property
    def supports_ensemble_forward(self) -> bool:
        """Whether ``ensemble_forward`` applies: always without batch norm; with it, where each
        ``BatchNorm1d`` is ``_batch_norm``'s kind (affine, tracking running statistics with a
        fixed momentum)."""
        return all(_batch_norm_applies(m) for m in self.modules()
                   if isinstance(m, nn.modules.batchnorm._BatchNorm))

    def ensemble_forward(self, params: TensorDictBase, observation: torch.Tensor,
                         action: torch.Tensor) -> torch.Tensor:
        """``forward`` for each of ``E`` parameter sets at once: ``params`` is this module's
        parameters stacked, a TensorDict of batch [E] keyed as ``named_parameters`` (each weight
        [E, out, in]); ``observation`` / ``action`` are [B, .] (the same batch for every set) or
        [E, B, .] (a batch per set). Returns [E, B, 1].

        Each layer is ``matmul(x, W^T) + b`` broadcast over the sets: the operations
        ``torch.vmap`` of ``forward`` runs, in the same order, so values and gradients are those
        of vmap bit for bit (``tests/test_learner.py``). A ``BatchNorm1d`` is ``_batch_norm``
        under its stacked parameters and running statistics (``params`` then holds the buffers
        too), in training or evaluation mode as that layer is."""
        if not self.supports_ensemble_forward:
            raise ValueError("ensemble_forward of a FusionCritic whose BatchNorm1d is not affine, "
                             "does not track running statistics or has momentum=None")
        fused = (_linear(params.get("state_embed"), observation)
                 + _linear(params.get("action_embed"), action))
        if not isinstance(self.fuse_norm, nn.Identity):
            fused = _batch_norm(self.fuse_norm, params.get("fuse_norm"), fused)
        x, head = self.fuse_act(fused), params.get("head")
        for i, layer in enumerate(self.head):
            if isinstance(layer, nn.Linear):
                x = _linear(head.get(str(i)), x)
            elif isinstance(layer, nn.BatchNorm1d):
                x = _batch_norm(layer, head.get(str(i)), x)
            else:
                x = layer(x)
        return x


def _linear(params: TensorDictBase, x: torch.Tensor) -> torch.Tensor:
    """An ``nn.Linear`` under its stacked parameters (``weight`` [E, out, in], ``bias`` [E, out]),
    as vmap lowers ``F.linear``: a broadcast matmul, then the bias."""
    return torch.matmul(x, params.get("weight").mT) + params.get("bias").unsqueeze(-2)


def _batch_norm_applies(layer: nn.Module) -> bool:
    return (isinstance(layer, nn.BatchNorm1d) and layer.affine and layer.track_running_stats
            and layer.momentum is not None)


def _batch_norm(layer: nn.BatchNorm1d, params: TensorDictBase, x: torch.Tensor) -> torch.Tensor:
    """``layer`` under its stacked parameters and running statistics (``weight``, ``bias``,
    ``running_mean``, ``running_var`` [E, C], ``num_batches_tracked`` [E]) on ``x`` [E, B, C], in
    ``layer``'s mode, as vmap's batch rule runs ``nn.BatchNorm1d.forward``: the E sets' features
    side by side as one [B, E * C] batch norm without affine terms (its running statistics views
    of the stacked ones, updated in place in training mode), laid out [E, C, B], times the weight,
    plus the bias, then [E, B, C]. The layout is the rule's, not a choice: the gradients' sums run
    in memory order, and only this one gives vmap's bit for bit."""
    sets, batch, width = x.shape
    out = nn.functional.batch_norm(
        x.movedim(0, 1).reshape(batch, sets * width), params.get("running_mean").view(-1),
        params.get("running_var").view(-1), None, None, layer.training, layer.momentum, layer.eps)
    if layer.training:
        params.get("num_batches_tracked").add_(1)
    out = out.transpose(0, 1).reshape(sets, width, batch)
    return (out * params.get("weight").unsqueeze(-1) + params.get("bias").unsqueeze(-1)
            ).transpose(1, 2)


def stacked_forward(net: nn.Module, params: TensorDictBase | None, x: torch.Tensor):
    """``net(x)`` for each of ``E`` parameter sets at once, as ``torch.vmap`` of a functional call
    computes it: ``params`` is ``net``'s parameters stacked (a TensorDict of batch [E] keyed as
    its submodules, ``TensorDict.from_module``'s layout), ``x`` is [E, B, .]. ``net`` is
    ``nn.Linear`` layers (each a broadcast matmul and bias, as vmap lowers ``F.linear``) in
    ``nn.Sequential`` containers, between modules without parameters or buffers (activations,
    ``NormalParamExtractor``: no entry in ``params``), which act elementwise or along the last dim
    and are called as they are."""
    if isinstance(net, nn.Linear):
        return _linear(params, x)
    if isinstance(net, nn.Sequential):
        for name, layer in net.named_children():
            x = stacked_forward(layer, params.get(name, None), x)
        return x
    if params is not None:
        raise ValueError(f"stacked_forward has no rule for {type(net).__name__}, which holds "
                         "parameters or buffers; it takes Linear layers in Sequential containers")
    return net(x)


def actor_trunk(obs_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """Fig. 4a without the output squashing: ``6 -> 200 ReLU6 -> 200 ReLU6 -> 10 ReLU -> out``.

    The deterministic actor appends ``Tanh`` (out = 2); the stochastic one uses the same trunk
    with out = 4 (loc and scale of a TanhNormal, the tanh then lives in the distribution)."""
    return mlp(obs_dim, hidden, trunk_activations(len(hidden)), out_dim=out_dim)


def deterministic_actor_net(obs_dim: int, hidden: Sequence[int], action_dim: int) -> nn.Sequential:
    """Fig. 4a: the trunk followed by tanh, so that actions lie in [-1, 1]."""
    net = actor_trunk(obs_dim, hidden, action_dim)
    net.append(nn.Tanh())
    return net


def zero_output_layer(net: nn.Module) -> None:
    """Zeroes the weights and bias of ``net``'s last ``Linear`` in place, so that its output
    before any squashing is 0 for every input."""
    last = [m for m in net.modules() if isinstance(m, nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()


__all__ = ["FusionCritic", "actor_trunk", "deterministic_actor_net", "mlp", "stacked_forward",
           "trunk_activations", "zero_output_layer"]
