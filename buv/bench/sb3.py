"""Stable-Baselines3 on ``buv/Tracking-v0``, configured like a ``buv`` training config: the baseline
of ``python -m buv.bench train`` and ``solve``. Needs the ``[bench]`` extra
(``pip install -e ".[bench]"``: SB3 and its contrib package, which has CrossQ); nothing else in
``buv`` imports Stable-Baselines3.

Equal settings: the Fig. 4 widths (actor 200-200-10, critic 200-200-10 on the concatenated
state and action, which is Fig. 4b's summed embeddings as one layer), ReLU6 activations (SB3 has
one activation for all layers; Fig. 4 ends both trunks in a ReLU), batch size, gamma, tau,
buffer size, and the actor's learning rate (SB3 has one rate for actor and critic); TD3's delay
and smoothing noise and SAC's initial temperature from the same config. One gradient update per
env step (``train_freq=1, gradient_steps=1``), uniform replay (SB3 has no prioritized replay),
and the actor stepped as often as ``buv``'s (the registry entry's policy delay: 1 for CrossQ,
whose SB3 default is 3). A setting the algorithm does not have (CrossQ's ``tau``: no target
networks) is not passed.
"""

from __future__ import annotations

import inspect


def sb3_class(name: str):
    """Stable-Baselines3's class for the registry algorithm ``name`` (the same name in any case:
    ``TD3``, ``CrossQ``), from SB3 or else its contrib package, or None when neither has it."""
    import stable_baselines3 as sb3

    packages = [sb3]
    try:
        import sb3_contrib

        packages.append(sb3_contrib)
    except ImportError:  # an older [bench] install: the rows SB3 itself has
        pass
    for package in packages:
        for attr in package.__all__:
            if attr.lower() == name.lower():
                return getattr(package, attr)
    return None


def sb3_model(cfg, seed: int = 0, learning_starts: int = 100, defaults: bool = False, **kwargs):
    """The SB3 model of ``cfg.algo.name`` on ``buv/Tracking-v0`` with ``cfg``'s env. ``defaults``:
    SB3's own hyper-parameters (only the env is ``cfg``'s). ``kwargs`` override either."""
    import gymnasium as gym
    from torch import nn

    import buv  # noqa: F401  (registers buv/Tracking-v0)
    from buv.algorithms import get_algorithm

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
        # The algorithm's own options (the actor's delay, TD3's smoothing noise, SAC's
        # temperature): read from the config, then kept where SB3's constructor has them.
        args.update(policy_delay=get_algorithm(name).policy_delay(a))
        if hasattr(a, "policy_noise"):
            args.update(target_policy_noise=a.policy_noise, target_noise_clip=a.noise_clip)
        if hasattr(a, "alpha_init"):
            args.update(ent_coef=a.alpha_init if a.fixed_alpha else f"auto_{a.alpha_init}")
        own = inspect.signature(cls).parameters
        args = {k: v for k, v in args.items() if k in own}
    args.update(kwargs)
    model = cls("MlpPolicy", env, **args)
    # SB3's default logger makes an empty $TMPDIR/SB3-<time> dir at every learn(); a logger set
    # on the model replaces it, and one without outputs writes nothing anywhere (verbose is 0).
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


__all__ = ["sb3_class", "sb3_model"]
