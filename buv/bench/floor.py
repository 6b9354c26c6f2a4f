"""Plain-torch floors: each algorithm's gradient step on the Fig. 4 networks with nothing around it.

No TensorDict, no TorchRL loss, no replay: tensors in, one summed ``backward()``, fused Adam per
network, ``torch._foreach_lerp_`` for the target networks, the periods of eq. 19 (FA, FQ) as
``buv``'s defaults use them. This is what an update of that algorithm costs on this machine in
eager torch, so ``buv``'s update divided by it (``x floor``) says how much its machinery costs.

Each floor is the algorithm as its paper states it, on ``buv``'s own ``nn.Module``s: DDPG (one
critic, target actor and critic); TD3 (twin critics, clipped target-policy smoothing, the actor and
its target every ``policy_delay`` updates); SAC (TanhNormal actor, twin critics and their targets,
a tuned temperature with its own Adam). Critic losses are importance-weighted squared TD errors
(the prioritized replay's weights), and each update returns ``|delta|`` for the priorities.
"""

from __future__ import annotations

import copy
import math

import torch
from torch import nn
from torch.func import functional_call

from buv.algorithms import AlgoConfig, TargetUpdateConfig
from buv.models import ModelConfig
from buv.models.networks import FusionCritic, actor_trunk, deterministic_actor_net


def _adam(module_or_params, lr: float) -> torch.optim.Adam:
    params = module_or_params.parameters() if isinstance(module_or_params, nn.Module) \
        else module_or_params
    return torch.optim.Adam(list(params), lr=lr, fused=True)


def _detached(module: nn.Module) -> dict[str, torch.Tensor]:
    return {k: p.detach() for k, p in module.named_parameters()}


class _Targets:
    """Target copies of ``modules`` moved by ``lerp_(tau)`` every ``period`` calls of ``tick``."""

    def __init__(self, modules: list[nn.Module], tau: float, period: int):
        self.targets = [copy.deepcopy(m).requires_grad_(False) for m in modules]
        self.src = [p for m in modules for p in m.parameters()]
        self.dst = [p for m in self.targets for p in m.parameters()]
        self.tau, self.period, self.count = tau, period, 0

    def tick(self) -> None:
        self.count += 1
        if self.count % self.period == 0:
            torch._foreach_lerp_(self.dst, self.src, self.tau)


class DDPGFloor:
    """Algorithm 1's update: critic on eq. 14's TD(0) target, the deterministic policy gradient."""

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig):
        self.gamma = algo.gamma
        self.actor = deterministic_actor_net(model.obs_dim, model.actor_hidden, model.action_dim)
        self.critic = FusionCritic(model.obs_dim, model.action_dim, model.critic_embed,
                                   model.critic_hidden)
        self.opt_actor, self.opt_critic = _adam(self.actor, algo.actor_lr), _adam(self.critic, algo.critic_lr)
        self.t_actor = _Targets([self.actor], target.tau, target.fa)
        self.t_critic = _Targets([self.critic], target.tau, target.fq)

    def update(self, obs, action, reward, next_obs, terminated, weight) -> torch.Tensor:
        with torch.no_grad():
            a_next = self.t_actor.targets[0](next_obs)
            y = reward + self.gamma * (~terminated) * self.t_critic.targets[0](next_obs, a_next)
        q = self.critic(obs, action)
        loss_critic = (weight * (q - y).pow(2)).mean()
        q_pi = functional_call(self.critic, _detached(self.critic), (obs, self.actor(obs)))
        loss_actor = -q_pi.mean()
        self.opt_actor.zero_grad(set_to_none=True)
        self.opt_critic.zero_grad(set_to_none=True)
        (loss_critic + loss_actor).backward()
        self.opt_critic.step()
        self.opt_actor.step()
        self.t_actor.tick()
        self.t_critic.tick()
        return (q - y).abs().detach().squeeze(-1)


class TD3Floor:
    """Fujimoto et al.'s TD3: min over twin target critics of a clipped-noise target action; the
    actor (on the first critic) and its target move every ``policy_delay`` updates."""

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig):
        self.gamma, self.delay = algo.gamma, algo.policy_delay
        self.noise, self.clip = algo.policy_noise, algo.noise_clip
        self.actor = deterministic_actor_net(model.obs_dim, model.actor_hidden, model.action_dim)
        self.critics = nn.ModuleList(
            FusionCritic(model.obs_dim, model.action_dim, model.critic_embed, model.critic_hidden)
            for _ in range(algo.num_qvalue_nets))
        self.opt_actor, self.opt_critic = _adam(self.actor, algo.actor_lr), _adam(self.critics, algo.critic_lr)
        self.t_actor = _Targets([self.actor], target.tau, target.fa)
        self.t_critic = _Targets(list(self.critics), target.tau, target.fq)
        self.count = 0

    def update(self, obs, action, reward, next_obs, terminated, weight) -> torch.Tensor:
        self.count += 1
        update_actor = self.count % self.delay == 0
        with torch.no_grad():
            a = self.t_actor.targets[0](next_obs)
            a = (a + (torch.randn_like(a) * self.noise).clamp(-self.clip, self.clip)).clamp(-1, 1)
            q_next = torch.stack([c(next_obs, a) for c in self.t_critic.targets]).amin(0)
            y = reward + self.gamma * (~terminated) * q_next
        qs = torch.stack([c(obs, action) for c in self.critics])
        loss = (weight * (qs - y).pow(2)).mean(-2).sum()
        if update_actor:
            c0 = self.critics[0]
            loss = loss - functional_call(c0, _detached(c0), (obs, self.actor(obs))).mean()
        self.opt_actor.zero_grad(set_to_none=True)
        self.opt_critic.zero_grad(set_to_none=True)
        loss.backward()
        self.opt_critic.step()
        self.t_critic.tick()
        if update_actor:
            self.opt_actor.step()
            self.t_actor.tick()
        return (qs - y).abs().amax(0).detach().squeeze(-1)


_LOG2 = math.log(2.0)


class SACFloor:
    """Haarnoja et al.'s SAC: a TanhNormal actor (``buv``'s biased-softplus scale), twin critics
    and their targets, the entropy temperature tuned towards ``-|a|``."""

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig):
        self.gamma = algo.gamma
        self.actor = actor_trunk(model.obs_dim, model.actor_hidden, 2 * model.action_dim)
        self.critics = nn.ModuleList(
            FusionCritic(model.obs_dim, model.action_dim, model.critic_embed, model.critic_hidden)
            for _ in range(algo.num_qvalue_nets))
        self.log_alpha = torch.tensor(math.log(algo.alpha_init), requires_grad=True)
        self.target_entropy = (-float(model.action_dim) if algo.target_entropy is None
                               else float(algo.target_entropy))
        self.opt_actor, self.opt_critic = _adam(self.actor, algo.actor_lr), _adam(self.critics, algo.critic_lr)
        self.opt_alpha = _adam([self.log_alpha], algo.alpha_lr)
        self.t_critic = _Targets(list(self.critics), target.tau, target.fq)
        self.scale_bias = math.log(math.expm1(1.0))  # softplus(0 + bias) = 1
        self.scale_lb = model.scale_lb

    def _sample(self, actor_params, obs) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.actor(obs) if actor_params is None else functional_call(self.actor, actor_params, (obs,))
        loc, raw = out.chunk(2, -1)
        scale = nn.functional.softplus(raw + self.scale_bias) + self.scale_lb
        u = loc + scale * torch.randn_like(loc)
        logp = (-0.5 * ((u - loc) / scale).pow(2) - scale.log() - 0.5 * math.log(2 * math.pi)
                - 2 * (_LOG2 - u - nn.functional.softplus(-2 * u))).sum(-1, keepdim=True)
        return torch.tanh(u), logp

    def update(self, obs, action, reward, next_obs, terminated, weight) -> torch.Tensor:
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            a_next, logp_next = self._sample(None, next_obs)
            q_next = torch.stack([c(next_obs, a_next) for c in self.t_critic.targets]).amin(0)
            y = reward + self.gamma * (~terminated) * (q_next - alpha * logp_next)
        qs = torch.stack([c(obs, action) for c in self.critics])
        loss_critic = (weight * (qs - y).pow(2)).mean(-2).sum()
        a_pi, logp = self._sample(None, obs)
        q_pi = torch.stack([functional_call(c, _detached(c), (obs, a_pi)) for c in self.critics])
        loss_actor = (alpha * logp - q_pi.amin(0)).mean()
        loss_alpha = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        for opt in (self.opt_actor, self.opt_critic, self.opt_alpha):
            opt.zero_grad(set_to_none=True)
        (loss_critic + loss_actor + loss_alpha).backward()
        for opt in (self.opt_critic, self.opt_actor, self.opt_alpha):
            opt.step()
        self.t_critic.tick()
        return (qs - y).abs().amax(0).detach().squeeze(-1)


# Keyed by the registry name each floor implements (the class name less "Floor", lower case).
FLOORS = {cls.__name__.removesuffix("Floor").lower(): cls for cls in (DDPGFloor, TD3Floor, SACFloor)}


def random_batch(batch_size: int, model: ModelConfig, generator: torch.Generator
                 ) -> tuple[torch.Tensor, ...]:
    """A replay-shaped batch of plain tensors: obs, action, reward, next obs, terminated, weight."""
    def r(*shape):
        return torch.randn(*shape, generator=generator)

    b = batch_size
    return (r(b, model.obs_dim), r(b, model.action_dim).clamp(-1, 1), r(b, 1), r(b, model.obs_dim),
            torch.rand(b, 1, generator=generator) < 0.02, torch.rand(b, 1, generator=generator) + 0.5)


__all__ = ["DDPGFloor", "FLOORS", "SACFloor", "TD3Floor", "random_batch"]
