"""PPO in the style of CleanRL's ``ppo_continuous_action.py`` (one file, the whole algorithm top to
bottom) on the batched BUV plant through gymnasium's vector API:

    python examples/cleanrl_ppo_vector.py --num-envs 64 --total-timesteps 500000

``gymnasium.make_vec("buv/Tracking-v0", num_envs=N, vectorization_mode="vector_entry_point")`` steps
all N vehicles in one set of tensors, with gymnasium 1.x's NEXT_STEP autoreset: the step after an
episode ends only resets that vehicle (its action is ignored, reward 0), so those transitions are
masked out of the loss, and the advantage recursion stops at ``terminated | truncated``
(bootstrapping from the final observation on truncation, which NEXT_STEP still returns).
Only gymnasium, torch and numpy: no TorchRL in the loop. ~1 min per 100k steps on one CPU core.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import buv  # noqa: F401  (registers buv/Tracking-v0 and its vector entry point)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--num-envs", type=int, default=64, help="vehicles simulated together")
    p.add_argument("--num-steps", type=int, default=64, help="steps per vehicle per rollout")
    p.add_argument("--total-timesteps", type=int, default=500_000, help="vehicle-steps in all")
    p.add_argument("--learning-rate", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.98)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--update-epochs", type=int, default=5)
    p.add_argument("--num-minibatches", type=int, default=8)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--save", default=None, help="write the actor's state_dict here at the end")
    return p.parse_args(argv)


def layer(i, o, std=2 ** 0.5):
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.zeros_(lin.bias)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int):
        super().__init__()
        self.critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                    layer(64, 1, 1.0))
        self.actor_mean = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                        layer(64, act_dim, 0.01))
        self.actor_logstd = nn.Parameter(torch.full((1, act_dim), -0.5))

    def value(self, x):
        return self.critic(x).squeeze(-1)

    def act(self, x, action=None):
        mean = self.actor_mean(x)
        dist = torch.distributions.Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(-1), dist.entropy().sum(-1), self.value(x)


def main(argv=None) -> dict:
    args = parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    envs = gym.wrappers.vector.RecordEpisodeStatistics(gym.make_vec(
        "buv/Tracking-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point"))
    n, T = args.num_envs, args.num_steps
    obs_dim, act_dim = envs.single_observation_space.shape[0], envs.single_action_space.shape[0]
    agent = Agent(obs_dim, act_dim)
    optim = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    obs_buf = torch.zeros(T, n, obs_dim)
    act_buf = torch.zeros(T, n, act_dim)
    logp_buf, rew_buf, val_buf = torch.zeros(T, n), torch.zeros(T, n), torch.zeros(T, n)
    term_buf, done_buf, valid_buf = torch.zeros(T, n), torch.zeros(T, n), torch.zeros(T, n)
    next_obs = torch.as_tensor(envs.reset(seed=args.seed)[0])
    autoreset = torch.zeros(n, dtype=torch.bool)  # these vehicles' next step is a reset step
    returns, t0 = [], time.perf_counter()
    iterations = max(1, args.total_timesteps // (n * T))
    for it in range(iterations):
        for t in range(T):  # collect
            obs_buf[t], valid_buf[t] = next_obs, (~autoreset).float()
            with torch.no_grad():
                action, logp, _, value = agent.act(next_obs)
            act_buf[t], logp_buf[t], val_buf[t] = action, logp, value
            next_obs, reward, term, trunc, info = envs.step(action.numpy())
            next_obs = torch.as_tensor(next_obs)
            rew_buf[t], term_buf[t] = torch.as_tensor(reward).float(), torch.as_tensor(term).float()
            autoreset = torch.as_tensor(term | trunc)
            done_buf[t] = autoreset.float()
            if "episode" in info:
                returns += info["episode"]["r"][info["_episode"]].tolist()
        with torch.no_grad():  # GAE; the next observation of step t is obs_buf[t + 1]
            next_value = agent.value(next_obs)
            adv, last = torch.zeros(T, n), torch.zeros(n)
            for t in reversed(range(T)):
                nv = next_value if t == T - 1 else val_buf[t + 1]
                delta = rew_buf[t] + args.gamma * nv * (1 - term_buf[t]) - val_buf[t]
                last = delta + args.gamma * args.gae_lambda * (1 - done_buf[t]) * last
                adv[t] = last
            ret = adv + val_buf
        b_obs, b_act = obs_buf.reshape(-1, obs_dim), act_buf.reshape(-1, act_dim)
        b_logp, b_adv, b_ret = logp_buf.reshape(-1), adv.reshape(-1), ret.reshape(-1)
        keep = valid_buf.reshape(-1).bool()  # drop the reset steps (their action did nothing)
        b_obs, b_act, b_logp, b_adv, b_ret = (x[keep] for x in (b_obs, b_act, b_logp, b_adv, b_ret))
        mb = max(1, len(b_obs) // args.num_minibatches)
        for _ in range(args.update_epochs):  # PPO's clipped surrogate
            for idx in torch.randperm(len(b_obs)).split(mb):
                _, logp, ent, value = agent.act(b_obs[idx], b_act[idx])
                ratio = (logp - b_logp[idx]).exp()
                a = b_adv[idx]
                a = (a - a.mean()) / (a.std() + 1e-8) if len(a) > 1 else a
                pg = torch.max(-a * ratio, -a * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef))
                loss = (pg.mean() + args.vf_coef * 0.5 * (value - b_ret[idx]).pow(2).mean()
                        - args.ent_coef * ent.mean())
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optim.step()
        recent = np.mean(returns[-100:]) if returns else float("nan")
        print(f"iter {it + 1}/{iterations}  steps {(it + 1) * n * T:>8}  "
              f"episodes {len(returns):>5}  return(last 100) {recent:8.2f}  "
              f"{(it + 1) * n * T / (time.perf_counter() - t0):,.0f} steps/s", flush=True)
    envs.close()
    if args.save:
        torch.save(agent.actor_mean.state_dict(), args.save)
    return {"episodes": len(returns), "returns": returns, "iterations": iterations}


if __name__ == "__main__":
    main()
