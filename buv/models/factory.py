"""``make_actor`` / ``make_critic``: the Fig. 4 networks wrapped as TorchRL modules.

Every algorithm sees the same keys: the actor reads ``observation`` and writes ``action`` in
[-1, 1]; the critic reads ``observation`` and ``action`` and writes ``state_action_value``. The
networks know no algorithm: the caller chooses a deterministic or a stochastic actor and a plain or
batch-normalised critic (an algorithm's registry entry says which it needs). An ensemble of
critics is one critic replicated by the TorchRL loss (``num_qvalue_nets``), which gives
independently initialised parameter sets behind one vmapped module; the critic can evaluate them
all in one batched forward (``FusionCritic.ensemble_forward``).
"""

from __future__ import annotations

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded, Composite, TensorSpec
from torchrl.envs.utils import ExplorationType
from torchrl.modules import Actor, ProbabilisticActor, TanhNormal, ValueOperator

from buv.models.config import ModelConfig
from buv.models.networks import (
    FusionCritic,
    actor_trunk,
    deterministic_actor_net,
    zero_output_layer,
)


def unbatched_action_spec(action_spec: TensorSpec, action_dim: int | None = None) -> Bounded:
    """The action spec of one vehicle, ``Bounded([-1, 1], shape=[action_dim])``.

    Accepts the env's batched ``action_spec`` ([N, 2]) or its ``full_action_spec`` (a
    ``Composite`` with an ``action`` entry): the losses (a target-policy clamp, a target
    entropy) need the per-vehicle bounds, not the batched ones. The algorithms assume the paper's
    normalised action space, so other bounds are an error rather than silently rescaled.
    """
    if isinstance(action_spec, Composite):
        action_spec = action_spec["action"]
    if not isinstance(action_spec, Bounded):
        raise ValueError(f"the action spec must be Bounded, got {type(action_spec).__name__}")
    n = action_spec.shape[-1] if action_dim is None else action_dim
    low = action_spec.space.low.reshape(-1, n)
    high = action_spec.space.high.reshape(-1, n)
    if not (torch.all(low == -1) and torch.all(high == 1)):
        raise ValueError("the action spec must be [-1, 1] on every fin (the Fig. 4 actor ends in "
                         f"tanh); got low={low[0].tolist()} high={high[0].tolist()}")
    return Bounded(low=-1.0, high=1.0, shape=(n,), device=action_spec.device,
                   dtype=action_spec.dtype)


def make_actor(cfg: ModelConfig | None = None, action_spec: TensorSpec | None = None,
               device: torch.device | str = "cpu", *, stochastic: bool = False
               ) -> TensorDictModule:
    """The policy of Fig. 4a: ``observation`` -> ``action`` in [-1, 1].

    ``stochastic=False``: a deterministic ``Actor`` (trunk + tanh). ``stochastic=True``: a
    ``ProbabilisticActor`` on the same trunk whose last layer emits ``loc`` and ``scale``
    (``NormalParamExtractor``) of a ``TanhNormal``; it samples under ``ExplorationType.RANDOM``
    (and outside any exploration context, as TorchRL's collectors expect) and returns
    ``tanh(loc)`` under ``DETERMINISTIC``. ``cfg.zero_actor_output`` zeroes the trunk's output
    layer after its default initialisation.
    """
    cfg = ModelConfig() if cfg is None else cfg
    spec = (Bounded(low=-1.0, high=1.0, shape=(cfg.action_dim,)) if action_spec is None
            else unbatched_action_spec(action_spec, cfg.action_dim))
    spec = spec.to(device)
    if stochastic:
        trunk = actor_trunk(cfg.obs_dim, cfg.actor_hidden, 2 * cfg.action_dim)
        if cfg.zero_actor_output:
            zero_output_layer(trunk)
        net = nn.Sequential(
            trunk, NormalParamExtractor(scale_mapping=cfg.scale_mapping, scale_lb=cfg.scale_lb),
        ).to(device)
        params = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
        return ProbabilisticActor(
            params, in_keys=["loc", "scale"], out_keys=["action"], spec=spec,
            distribution_class=TanhNormal,
            distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
            default_interaction_type=ExplorationType.RANDOM, return_log_prob=False)
    net = deterministic_actor_net(cfg.obs_dim, cfg.actor_hidden, cfg.action_dim)
    if cfg.zero_actor_output:
        zero_output_layer(net)
    net = net.to(device)
    return Actor(net, in_keys=["observation"], out_keys=["action"], spec=spec)


def make_critic(cfg: ModelConfig | None = None, device: torch.device | str = "cpu", *,
                batch_norm: bool = False) -> ValueOperator:
    """Q(s, a) of Fig. 4b: (``observation``, ``action``) -> ``state_action_value`` [1].

    One critic; an ensemble is made by the loss (``num_qvalue_nets``). ``batch_norm=True``
    normalises each hidden layer's pre-activation over the batch (``FusionCritic``), for
    algorithms without target networks that rely on it."""
    cfg = ModelConfig() if cfg is None else cfg
    net = FusionCritic(cfg.obs_dim, cfg.action_dim, cfg.critic_embed, cfg.critic_hidden,
                       batch_norm_momentum=cfg.batch_norm_momentum if batch_norm else None)
    return ValueOperator(net.to(device), in_keys=["observation", "action"],
                         out_keys=["state_action_value"])


__all__ = ["ModelConfig", "make_actor", "make_critic", "unbatched_action_spec"]
