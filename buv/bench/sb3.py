"""Stable-Baselines3 on ``buv/Tracking-v0``, configured like a ``buv`` training config: the baseline
of ``python -m buv.bench train`` and ``solve``. Needs the ``[bench]`` extra
(``pip install -e ".[bench]"``); nothing else in ``buv`` imports Stable-Baselines3.

Equal settings: the Fig. 4 widths (actor 200-200-10, critic 200-200-10 on the concatenated
state and action, which is Fig. 4b's summed embeddings as one layer), ReLU6 activations (SB3 has
one activation for all layers; Fig. 4 ends both trunks in a ReLU), batch size, gamma, tau,
buffer size, and the actor's learning rate (SB3 has one rate for actor and critic); TD3's delay
and smoothing noise and SAC's initial temperature from the same config. One gradient update per
env step (``train_freq=1, gradient_steps=1``), uniform replay (SB3 has no prioritized replay).
"""

from __future__ import annotations

import inspect
import time

import torch


def sb3_class(name: str):
    """Stable-Baselines3's class for the registry algorithm ``name`` (the same name in upper
    case), or None when SB3 has none."""
    import stable_baselines3 as sb3

    return getattr(sb3, name.upper(), None)


def sb3_model(cfg, seed: int = 0, learning_starts: int = 100, defaults: bool = False, **kwargs):
    """The SB3 model of ``cfg.algo.name`` on ``buv/Tracking-v0`` with ``cfg``'s env. ``defaults``:
    SB3's own hyper-parameters (only the env is ``cfg``'s). ``kwargs`` override either."""
    import gymnasium as gym
    from torch import nn

    import buv  # noqa: F401  (registers buv/Tracking-v0)

    name = cfg.algo.name
    cls = sb3_class(name)
    if cls is None:
        raise ValueError(f"algo.name={name!r} has no Stable-Baselines3 counterpart")
    env = gym.make("buv/Tracking-v0", cfg=cfg.env)
    a, m = cfg.algo, cfg.model
    args: dict = {"seed": seed, "device": "cpu", "verbose": 0}
    if not defaults:
        args.update(
            learning_rate=a.actor_lr, batch_size=a.batch_size, gamma=a.gamma,
            tau=cfg.target_update.tau, buffer_size=cfg.replay.size, learning_starts=learning_starts,
            train_freq=1, gradient_steps=1,
            policy_kwargs={"net_arch": {"pi": list(m.actor_hidden),
                                        "qf": [m.critic_embed, *m.critic_hidden]},
                           "activation_fn": nn.ReLU6})
        # The algorithm's own options, where both have them (TD3's delay and smoothing noise,
        # SAC's temperature): read from the config, matched to SB3's constructor.
        own = inspect.signature(cls).parameters
        if "policy_delay" in own and hasattr(a, "policy_delay"):
            args.update(policy_delay=a.policy_delay, target_policy_noise=a.policy_noise,
                        target_noise_clip=a.noise_clip)
        if "ent_coef" in own and hasattr(a, "alpha_init"):
            args.update(ent_coef=a.alpha_init if a.fixed_alpha else f"auto_{a.alpha_init}")
    args.update(kwargs)
    model = cls("MlpPolicy", env, **args)
    # SB3's default logger makes an empty $TMPDIR/SB3-<time> dir at every learn(); a logger set
    # on the model replaces it, and one without outputs writes nothing anywhere (verbose is 0).
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def sb3_update_rate(cfg, steps: int) -> float | None:
    """SB3's env steps (= gradient updates) per second after its warm-up, or None when SB3 has no
    such algorithm. One torch thread, as ``buv``."""
    if sb3_class(cfg.algo.name) is None:
        return None
    torch.set_num_threads(1)
    warm = min(200, steps)
    model = sb3_model(cfg, learning_starts=warm)
    model.learn(warm + 5)  # fills the warm-up and runs the first updates
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


__all__ = ["sb3_class", "sb3_model", "sb3_update_rate"]
