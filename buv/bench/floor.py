"""Plain-torch floors: each algorithm's gradient step on the Fig. 4 networks with nothing around it.

No TensorDict, no TorchRL loss, no replay: tensors in, one summed ``backward()``, fused Adam per
network, ``torch._foreach_lerp_`` for the target networks, the periods of eq. 19 (FA, FQ) as
``buv``'s defaults use them. This is what an update of that algorithm costs on this machine in
eager torch, so ``buv``'s update divided by it (``x floor``) says how much its machinery costs.
Each floor is built on the device of the run it is compared with (``device``, the train config's),
so that on a GPU both sides of ``x floor`` run there.

Each floor is the algorithm as its paper states it, on ``buv``'s own ``nn.Module``s: DDPG (one
critic, target actor and critic); TD3 (twin critics, clipped target-policy smoothing, the actor and
its target every ``policy_delay`` updates); SAC (TanhNormal actor, twin critics and their targets,
a tuned temperature with its own Adam); CrossQ (SAC's actor and temperature, batch-normalised twin
critics without targets, one joint forward pass over the current and next batches); REDQ (SAC's
actor and temperature, an ensemble of critics and their targets, the target's min over a random
subset of them, the actor on the ensemble's mean). Critic losses are importance-weighted squared
TD errors (the prioritized replay's weights), and each update returns ``|delta|`` for the
priorities.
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

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig,
                 device: torch.device | str = "cpu"):
        self.gamma = algo.gamma
        self.actor = deterministic_actor_net(model.obs_dim, model.actor_hidden,
                                             model.action_dim).to(device)
        self.critic = FusionCritic(model.obs_dim, model.action_dim, model.critic_embed,
                                   model.critic_hidden).to(device)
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

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig,
                 device: torch.device | str = "cpu"):
        self.gamma, self.delay = algo.gamma, algo.policy_delay
        self.noise, self.clip = algo.policy_noise, algo.noise_clip
        self.actor = deterministic_actor_net(model.obs_dim, model.actor_hidden,
                                             model.action_dim).to(device)
        self.critics = nn.ModuleList(
            FusionCritic(model.obs_dim, model.action_dim, model.critic_embed, model.critic_hidden)
            for _ in range(algo.num_qvalue_nets)).to(device)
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


class _EntropyFloor:
    """What the maximum-entropy floors share: a TanhNormal actor (``buv``'s biased-softplus scale),
    ``num_qvalue_nets`` critics, the temperature log(alpha) tuned towards ``-|a|`` with its own
    Adam."""

    def __init__(self, algo: AlgoConfig, model: ModelConfig, device: torch.device | str = "cpu",
                 batch_norm_momentum: float | None = None):
        self.gamma = algo.gamma
        self.actor = actor_trunk(model.obs_dim, model.actor_hidden, 2 * model.action_dim).to(device)
        self.critics = nn.ModuleList(
            FusionCritic(model.obs_dim, model.action_dim, model.critic_embed, model.critic_hidden,
                         batch_norm_momentum=batch_norm_momentum)
            for _ in range(algo.num_qvalue_nets)).to(device)
        self.log_alpha = torch.tensor(math.log(algo.alpha_init), device=device, requires_grad=True)
        self.target_entropy = (-float(model.action_dim) if algo.target_entropy is None
                               else float(algo.target_entropy))
        self.opt_actor, self.opt_critic = _adam(self.actor, algo.actor_lr), _adam(self.critics, algo.critic_lr)
        self.opt_alpha = _adam([self.log_alpha], algo.alpha_lr)
        self.scale_bias = math.log(math.expm1(1.0))  # softplus(0 + bias) = 1
        self.scale_lb = model.scale_lb

    def _sample(self, obs) -> tuple[torch.Tensor, torch.Tensor]:
        loc, raw = self.actor(obs).chunk(2, -1)
        scale = nn.functional.softplus(raw + self.scale_bias) + self.scale_lb
        u = loc + scale * torch.randn_like(loc)
        logp = (-0.5 * ((u - loc) / scale).pow(2) - scale.log() - 0.5 * math.log(2 * math.pi)
                - 2 * (_LOG2 - u - nn.functional.softplus(-2 * u))).sum(-1, keepdim=True)
        return torch.tanh(u), logp

    def _step(self, loss_critic, loss_actor, logp) -> None:
        """The temperature's loss joins the others; one backward, every Adam stepped."""
        loss_alpha = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        for opt in (self.opt_actor, self.opt_critic, self.opt_alpha):
            opt.zero_grad(set_to_none=True)
        (loss_critic + loss_actor + loss_alpha).backward()
        for opt in (self.opt_critic, self.opt_actor, self.opt_alpha):
            opt.step()


class SACFloor(_EntropyFloor):
    """Haarnoja et al.'s SAC: twin critics and their targets, the actor on the min of the critics,
    the next state's soft value from the current actor."""

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig,
                 device: torch.device | str = "cpu"):
        super().__init__(algo, model, device)
        self.t_critic = _Targets(list(self.critics), target.tau, target.fq)

    def update(self, obs, action, reward, next_obs, terminated, weight) -> torch.Tensor:
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            a_next, logp_next = self._sample(next_obs)
            q_next = torch.stack([c(next_obs, a_next) for c in self.t_critic.targets]).amin(0)
            y = reward + self.gamma * (~terminated) * (q_next - alpha * logp_next)
        qs = torch.stack([c(obs, action) for c in self.critics])
        loss_critic = (weight * (qs - y).pow(2)).mean(-2).sum()
        a_pi, logp = self._sample(obs)
        q_pi = torch.stack([functional_call(c, _detached(c), (obs, a_pi)) for c in self.critics])
        self._step(loss_critic, (alpha * logp - q_pi.amin(0)).mean(), logp)
        self.t_critic.tick()
        return (qs - y).abs().amax(0).detach().squeeze(-1)


class CrossQFloor(_EntropyFloor):
    """Bhatt et al.'s CrossQ: SAC without target networks. The batch-normalised critics see the
    current and the next state-action batches in one forward pass (one set of batch statistics),
    the target is that pass's next half with its gradient stopped, and the actor is judged by the
    critics in eval mode (their running statistics)."""

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig,
                 device: torch.device | str = "cpu"):
        super().__init__(algo, model, device, batch_norm_momentum=model.batch_norm_momentum)

    def update(self, obs, action, reward, next_obs, terminated, weight) -> torch.Tensor:
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            a_next, logp_next = self._sample(next_obs)
        joint_obs, joint_action = torch.cat([obs, next_obs]), torch.cat([action, a_next])
        qs, q_next = torch.stack([c(joint_obs, joint_action) for c in self.critics]).chunk(2, 1)
        y = (reward + self.gamma * (~terminated) * (q_next.amin(0) - alpha * logp_next)).detach()
        loss_critic = (weight * (qs - y).pow(2)).mean(-2).sum()
        a_pi, logp = self._sample(obs)
        self.critics.eval()
        q_pi = torch.stack([functional_call(c, _detached(c), (obs, a_pi)) for c in self.critics])
        self.critics.train()
        self._step(loss_critic, (alpha * logp - q_pi.amin(0)).mean(), logp)
        return (qs - y).abs().amax(0).detach().squeeze(-1)


class REDQFloor(_EntropyFloor):
    """Chen et al.'s REDQ: an ensemble of ``num_qvalue_nets`` critics and their targets, each
    regressed on one target, the min over a random ``sub_sample_len`` of the target critics; the
    actor on the ensemble's mean. Every term every update (REDQ's update-to-data ratio is the
    collector's)."""

    def __init__(self, algo: AlgoConfig, target: TargetUpdateConfig, model: ModelConfig,
                 device: torch.device | str = "cpu"):
        super().__init__(algo, model, device)
        self.t_critic = _Targets(list(self.critics), target.tau, target.fq)
        self.sub_sample_len = algo.sub_sample_len
        self.log_alpha_range = (math.log(algo.min_alpha), math.log(algo.max_alpha))

    def update(self, obs, action, reward, next_obs, terminated, weight) -> torch.Tensor:
        alpha = self.log_alpha.detach().clamp(*self.log_alpha_range).exp()
        with torch.no_grad():
            a_next, logp_next = self._sample(next_obs)
            subset = torch.randperm(len(self.critics))[:self.sub_sample_len].tolist()
            q_next = torch.stack([self.t_critic.targets[i](next_obs, a_next) for i in subset]).amin(0)
            y = reward + self.gamma * (~terminated) * (q_next - alpha * logp_next)
        qs = torch.stack([c(obs, action) for c in self.critics])
        loss_critic = (weight * (qs - y).pow(2)).mean(-2).sum()
        a_pi, logp = self._sample(obs)
        q_pi = torch.stack([functional_call(c, _detached(c), (obs, a_pi)) for c in self.critics])
        self._step(loss_critic, (alpha * logp - q_pi.mean(0)).mean(), logp)
        self.t_critic.tick()
        return (qs - y).abs().amax(0).detach().squeeze(-1)


# Keyed by the registry name each floor implements (the class name less "Floor", lower case).
FLOORS = {cls.__name__.removesuffix("Floor").lower(): cls
          for cls in (DDPGFloor, TD3Floor, SACFloor, CrossQFloor, REDQFloor)}


def random_batch(batch_size: int, model: ModelConfig, generator: torch.Generator,
                 device: torch.device | str = "cpu") -> tuple[torch.Tensor, ...]:
    """A replay-shaped batch of plain tensors on ``device``: obs, action, reward, next obs,
    terminated, weight (drawn on the CPU from ``generator``, so every device gets the same
    batch)."""
    def r(*shape):
        return torch.randn(*shape, generator=generator)

    b = batch_size
    batch = (r(b, model.obs_dim), r(b, model.action_dim).clamp(-1, 1), r(b, 1), r(b, model.obs_dim),
             torch.rand(b, 1, generator=generator) < 0.02, torch.rand(b, 1, generator=generator) + 0.5)
    return tuple(t.to(device) for t in batch)


__all__ = ["FLOORS", "CrossQFloor", "DDPGFloor", "REDQFloor", "SACFloor", "TD3Floor",
           "random_batch"]
