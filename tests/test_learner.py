"""The Learner: one gradient step per call for every registered algorithm, priorities, delays,
optimizer groups, determinism."""

import importlib

import pytest
import torch
from tensordict import TensorDict

import buv
from buv.algorithms import ALGORITHMS, EntropyConfig, Learner, TargetUpdateConfig, get_algorithm
from buv.config import ConfigError, load_config
from buv.replay import ReplayConfig, make_replay_buffer

torch.set_num_threads(1)
ALGOS = list(ALGORITHMS)
ENTROPY_ALGOS = [n for n, a in ALGORITHMS.items() if issubclass(a.config, EntropyConfig)]


@pytest.fixture(scope="module")
def env():
    return buv.make_env(4, seed=0)


@pytest.fixture(scope="module")
def transitions(env):
    """128 transitions of random actions from the real env (4 vehicles x 32 steps)."""
    torch.manual_seed(0)
    return env.rollout(32, break_when_any_done=False).reshape(-1)


def _learner(algo, env, seed=0, target=None, aux_weight=0.0, total_updates=None, **algo_kw):
    torch.manual_seed(seed)
    entry = get_algorithm(algo)
    actor = entry.make_actor(action_spec=env.action_spec)
    critic = entry.make_critic()
    return Learner(entry.config(**algo_kw), target or TargetUpdateConfig(), actor,
                   critic, env.action_spec, aux_weight=aux_weight, total_updates=total_updates)


def _flat(params) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1) for p in params.values(True, True)])


@pytest.mark.parametrize("algo", ALGOS)
def test_update_on_env_batch_writes_a_detached_nonnegative_td_error_per_sample(algo, env,
                                                                               transitions):
    learner = _learner(algo, env)
    batch = transitions[:32].clone()
    metrics = learner.update(batch)
    td = batch["td_error"]
    assert td.shape == (32,) and not td.requires_grad and (td >= 0).all()
    assert metrics.batch_size == torch.Size([])
    for k, v in metrics.items():
        assert v.shape == () and not v.requires_grad, k
    assert torch.isfinite(metrics["loss_critic"])


@pytest.mark.parametrize("algo", ALGOS)
def test_prioritized_replay_draws_high_td_transitions_more_often(algo, env, transitions):
    learner = _learner(algo, env)
    data = transitions.clone()
    high = torch.zeros(len(data), dtype=torch.bool)
    high[::8] = True  # 16 of 128 transitions get a huge reward, hence a huge |delta|
    data["next", "reward"][high] = 50.0
    cfg = ReplayConfig(kind="prioritized", size=len(data), alpha=0.6, beta=0.4)
    rb = make_replay_buffer(cfg, batch_size=4000)
    data["index"] = rb.extend(data)
    learner.update(data)
    rb.update_tensordict_priority(data)
    p = (data["td_error"] + cfg.eps) ** cfg.alpha
    expected = (p[high].sum() / p.sum()).item()
    drawn = rb.sample()["index"]
    measured = high[drawn].float().mean().item()
    assert expected > 2 * high.float().mean().item()
    assert measured == pytest.approx(expected, abs=0.04)


def test_uniform_replay_ignores_priorities(env, transitions):
    rb = make_replay_buffer(ReplayConfig(kind="uniform", size=128), batch_size=16)
    data = transitions.clone()
    rb.extend(data)
    _learner("ddpg", env).update(data)
    rb.update_tensordict_priority(data)  # a no-op, so the loop need not branch
    assert rb.sample().shape == (16,)


def test_td3_updates_actor_and_its_target_only_every_policy_delay_updates(env, transitions):
    learner = _learner("td3", env, target=TargetUpdateConfig(kind="periodic", fa=1, fq=1),
                       policy_delay=2)
    lm = learner.loss_module
    batch = transitions[:32].clone()
    for n in range(1, 7):
        actor0, target0 = _flat(lm.actor_network_params), _flat(lm.target_actor_network_params)
        critic0 = _flat(lm.qvalue_network_params)
        m = learner.update(batch)
        actor_moved = not torch.equal(actor0, _flat(lm.actor_network_params))
        target_moved = not torch.equal(target0, _flat(lm.target_actor_network_params))
        assert actor_moved == target_moved == (n % 2 == 0) == bool(m["actor_updated"]), n
        assert not torch.equal(critic0, _flat(lm.qvalue_network_params))
    assert learner.num_updates == 6 and learner.num_actor_updates == 3


def test_td3_actor_term_on_the_first_critic_alone_equals_torchrls_actor_loss(env, transitions):
    """The value and the actor's gradient of TD3's actor term (the first critic called alone, on
    tensors) are ``TD3Loss.actor_loss``'s (which runs both critics and keeps the first), with the
    replay's priority weights in the batch, and neither reaches a critic's parameters; after
    updates and after ``load_state_dict`` into a learner whose lean calls already existed."""
    from buv.algorithms.registry.td3 import actor_term, lean_calls
    from buv.algorithms.standing import made_once

    batch, learners = _weighted_batch_and_moved_learners("td3", env, transitions, 3, updates=4)
    for lm in (_learner("td3", env).loss_module, *(learner.loss_module for learner in learners)):
        calls = made_once(lm, lean_calls)
        assert calls is not None

        def value_and_grads(fn, lm=lm):
            params = list(lm.actor_network_params.values(True, True))
            critic = list(lm.qvalue_network_params.values(True, True))
            loss = fn()
            grads = torch.autograd.grad(loss, params + critic, allow_unused=True)
            return loss.detach(), grads[:len(params)], grads[len(params):]

        ref, ref_actor, ref_critic = value_and_grads(lambda lm=lm: lm.actor_loss(batch)[0])
        got, got_actor, got_critic = value_and_grads(
            lambda lm=lm, calls=calls: actor_term(lm, batch, calls))
        torch.testing.assert_close(got, ref, rtol=1e-6, atol=1e-7)
        for g, r in zip(got_actor, ref_actor, strict=True):
            torch.testing.assert_close(g, r, rtol=1e-5, atol=1e-7)
        assert all(g is None for g in got_critic) and all(g is None for g in ref_critic)
        unweighted = batch.exclude("priority_weight")
        assert not torch.allclose(actor_term(lm, unweighted, calls), got)  # the weights count


def _weighted_batch_and_moved_learners(algo, env, transitions, seed, updates):
    """A batch of 32 with priority weights and n-step counts, and two learners whose networks and
    targets (moved on every update) have left their start: one after ``updates`` updates, one
    that updated once (so its standing modules exist) and then loaded the first's state."""
    from buv.algorithms.base import STEPS_KEY

    gen = torch.Generator().manual_seed(seed)
    batch = transitions[:32].clone()
    batch["priority_weight"] = torch.rand(32, generator=gen) + 0.5
    batch[STEPS_KEY] = torch.randint(1, 4, (32, 1), generator=gen)
    every = TargetUpdateConfig(kind="periodic", fa=1, fq=1)
    src = _learner(algo, env, seed=1, target=every)
    for _ in range(updates):
        src.update(transitions[torch.randint(len(transitions), (32,), generator=gen)])
    dst = _learner(algo, env, seed=2, target=every)
    dst.update(batch.clone())
    dst.load_state_dict(src.state_dict())
    return batch, (src, dst)


def test_ddpg_terms_on_standing_networks_equal_torchrls_loss_value_and_loss_actor(env, transitions):
    """DDPG's terms, its four network calls made on tensors by standing networks
    (``buv.algorithms.standing``), are ``DDPGLoss.loss_value`` / ``loss_actor`` bit for bit
    (values, gradients, |delta|), with priority weights and n-step discounts in the batch, after
    updates have moved the networks and their targets, and after ``load_state_dict`` into a
    learner whose standing networks already existed; the loss's state dict gains nothing."""
    from buv.algorithms.registry.ddpg import compute_terms, standing_nets

    keys = set(_learner("ddpg", env).loss_module.state_dict())
    batch, (src, dst) = _weighted_batch_and_moved_learners("ddpg", env, transitions, 4, updates=3)
    assert set(dst.loss_module.state_dict()) == keys

    for learner in (src, dst):
        lm = learner.loss_module
        params = [*lm.actor_network_params.values(True, True),
                  *lm.value_network_params.values(True, True)]

        def value_and_grads(loss, params=params):
            return loss.detach(), torch.autograd.grad(loss, params, allow_unused=True)

        ref_critic, meta = lm.loss_value(batch.clone())
        ref_actor = lm.loss_actor(batch.clone())[0]
        terms = compute_terms(lm, batch.clone(), update_actor=True)
        for got, ref in ((terms.losses["critic"], ref_critic), (terms.losses["actor"], ref_actor)):
            (v, g), (rv, rg) = value_and_grads(got), value_and_grads(ref)
            assert torch.equal(v, rv)
            for a, b in zip(g, rg, strict=True):
                assert (a is None and b is None) or torch.equal(a, b)
        assert torch.equal(terms.td_error, (meta["pred_value"] - meta["target_value"]).abs())
        nets = standing_nets(lm)
        assert all(a is b for a, b in zip(nets.critic.parameters(),
                                          lm.value_network_params.values(True, True), strict=True))
    assert not torch.equal(src.loss_module.target_actor_network_params["module", "0", "weight"],
                           src.loss_module.actor_network_params["module", "0", "weight"])


def test_td3_critic_term_on_tensors_equals_torchrls_value_loss(env, transitions):
    """TD3's critic term (its actor and target actor as standing networks, the critics' ensemble
    forward, on tensors) is ``TD3Loss.value_loss`` bit for bit: the loss, its gradient, the
    predictions and the target, the smoothing noise drawn from the same place of the generator;
    after updates and after ``load_state_dict`` into a learner whose lean calls already existed."""
    from buv.algorithms.registry.td3 import critic_term, lean_calls
    from buv.algorithms.standing import made_once

    batch, learners = _weighted_batch_and_moved_learners("td3", env, transitions, 5, updates=4)
    for learner in learners:
        lm = learner.loss_module
        calls = made_once(lm, lean_calls)
        assert calls is not None
        params = list(lm.qvalue_network_params.values(True, True))
        torch.manual_seed(9)
        ref, meta = lm.value_loss(batch.clone())
        after_ref = torch.rand(3)
        torch.manual_seed(9)
        got, pred, target = critic_term(lm, batch.clone(), calls)
        assert torch.equal(torch.rand(3), after_ref)  # the same draws, in the same place
        assert torch.equal(got, ref)
        assert torch.equal(pred, meta["pred_value"]) and torch.equal(target, meta["target_value"])
        for a, b in zip(torch.autograd.grad(got, params), torch.autograd.grad(ref, params),
                        strict=True):
            assert torch.equal(a, b)


@pytest.mark.parametrize("algo,seed", [("sac", 6), ("redq", 7), ("crossq", 8)])
def test_entropy_terms_equal_torchrls_forward(algo, seed, env, transitions):
    """SAC's, REDQ's and CrossQ's terms (the actor's draws as tensor operations, SAC's and
    CrossQ's on a standing network, REDQ's under its stacked online and target parameters by
    ``stacked_forward``; the critics by their ensemble forward on tensors, CrossQ's batch
    normalised) are their TorchRL loss's ``forward`` bit for bit: the three losses, their
    gradients, |delta| (REDQ's from forward's delta^2), the temperature and entropy, CrossQ's
    running statistics afterwards, the generator at the same place afterwards (REDQ's subset and
    the draws); after updates and after ``load_state_dict`` into a learner whose lean calls
    already existed; the priority weights count."""
    from buv.algorithms.standing import made_once

    module = importlib.import_module(f"buv.algorithms.registry.{algo}")
    batch, learners = _weighted_batch_and_moved_learners(algo, env, transitions, seed, updates=3)
    for learner in learners:
        lm = learner.loss_module
        assert made_once(lm, module.lean_calls) is not None
        params = [p for p in (*lm.actor_network_params.values(True, True),
                              *lm.qvalue_network_params.values(True, True), lm.log_alpha)
                  if p.requires_grad]
        buffers = [b for b in lm.qvalue_network_params.values(True, True) if not b.requires_grad]
        assert bool(buffers) == (algo == "crossq")  # its batch norms' running statistics
        before = [b.clone() for b in buffers]
        torch.manual_seed(11)
        ref_batch = batch.clone()
        ref = lm(ref_batch)
        after_ref = torch.rand(3)
        terms = (("critic", "loss_qvalue"), ("actor", "loss_actor"), ("alpha", "loss_alpha"))
        ref_grads = {term: torch.autograd.grad(ref[key], params, allow_unused=True,
                                               retain_graph=True) for term, key in terms}
        moved = [b.clone() for b in buffers]
        for b, v in zip(buffers, before, strict=True):
            b.copy_(v)
        torch.manual_seed(11)
        got = module.compute_terms(lm, batch.clone(), True)
        assert torch.equal(torch.rand(3), after_ref)  # the same draws, in the same place
        assert all(torch.equal(b, m) for b, m in zip(buffers, moved, strict=True))
        assert not buffers or any(not torch.equal(b, v)
                                  for b, v in zip(buffers, before, strict=True))
        delta = ref_batch["td_error"]
        assert torch.equal(got.td_error, delta.sqrt() if algo == "redq" else delta)
        assert all(torch.equal(got.extra[k], ref[k]) for k in ("alpha", "entropy"))
        assert set(got.losses) == {"critic", "actor", "alpha"}
        for term, key in terms:
            assert torch.equal(got.losses[term], ref[key]), term
            grads = torch.autograd.grad(got.losses[term], params, allow_unused=True,
                                        retain_graph=True)
            for a, b, p in zip(grads, ref_grads[term], params, strict=True):
                # an absent gradient is one of zeros (the learner sums the terms' backward):
                # REDQ's targets off the graph, where forward's carry zeros to the actor
                a, b = (torch.zeros_like(p) if g is None else g for g in (a, b))
                assert torch.equal(a, b), term
    unweighted = batch.exclude("priority_weight")
    torch.manual_seed(11)
    assert not torch.equal(module.compute_terms(lm, unweighted, True).losses["critic"],
                           got.losses["critic"])


def test_stacked_forward_is_vmap_of_the_network_bit_for_bit():
    """``stacked_forward`` of the SAC actor's network under stacked parameter sets equals
    ``torch.vmap`` of its functional call, values and gradients; a module with state it has no
    rule for is refused by name."""
    from tensordict import TensorDict

    from buv.algorithms.tanh_normal import distribution_network
    from buv.models.networks import stacked_forward

    torch.manual_seed(3)
    net = distribution_network(get_algorithm("sac").make_actor())
    params = TensorDict.from_modules(net, net).apply(lambda t: t + 0.01 * torch.randn_like(t))
    params = params.apply(lambda t: t.detach().requires_grad_())
    x = torch.randn(2, 16, 6)

    def one(p, xi):
        with p.to_module(net):
            return net(xi)

    ref = torch.vmap(one, (0, 0))(params, x)
    got = stacked_forward(net, params, x)
    leaves = list(params.values(True, True))
    for r, g in zip(ref, got, strict=True):
        assert torch.equal(r, g)
        for a, b in zip(torch.autograd.grad(r.sum(), leaves, retain_graph=True),
                        torch.autograd.grad(g.sum(), leaves, retain_graph=True), strict=True):
            assert torch.equal(a, b)
    with pytest.raises(ValueError, match="BatchNorm1d"):
        stacked_forward(torch.nn.BatchNorm1d(6), params, x)


def test_sac_keeps_torchrls_forward_for_an_actor_its_draw_does_not_stand_for(env, transitions):
    """An actor whose TanhNormal is not ``buv.models``' (here ``tanh_loc=True``) is drawn from by
    ``SACLoss.forward`` itself: the lean draw would compute another distribution."""
    from torchrl.modules import ProbabilisticActor, TanhNormal

    from buv.algorithms.registry.sac import lean_calls
    from buv.algorithms.standing import made_once
    from buv.algorithms.tanh_normal import distribution_network

    entry = get_algorithm("sac")
    own = entry.make_actor(action_spec=env.action_spec)
    assert distribution_network(own) is own.module[0].module
    other = ProbabilisticActor(own.module[0], in_keys=["loc", "scale"], out_keys=["action"],
                               spec=own.spec["action"], distribution_class=TanhNormal,
                               distribution_kwargs={"low": -1.0, "high": 1.0, "tanh_loc": True})
    assert distribution_network(other) is None
    learner = Learner(entry.config(), TargetUpdateConfig(), other, entry.make_critic(),
                      env.action_spec)
    learner.update(transitions[:32].clone())
    assert made_once(learner.loss_module, lean_calls) is None


@pytest.mark.parametrize("algo", ["ddpg", "td3"])
def test_deterministic_terms_keep_torchrls_for_an_actor_that_is_not_a_plain_network(
        algo, env, transitions):
    """A safe ``Actor`` (a forward hook projects its output onto the spec) is not called as its
    network on tensors: DDPG's and TD3's terms are then the loss's own methods (their values and
    |delta| those methods' bit for bit), and the learner updates with them."""
    from torchrl.modules import Actor

    from buv.algorithms.standing import made_once, plain_network

    module = importlib.import_module(f"buv.algorithms.registry.{algo}")
    make = module._make_nets if algo == "ddpg" else module.lean_calls
    entry = get_algorithm(algo)
    own = entry.make_actor(action_spec=env.action_spec)
    assert plain_network(own, ["observation"], ["action"]) is own.module
    batch = transitions[:32].clone()
    safe = Actor(own.module, in_keys=["observation"], out_keys=["action"], spec=own.spec,
                 safe=True)
    assert plain_network(safe, ["observation"], ["action"]) is None
    torch.manual_seed(0)
    learner = Learner(entry.config(), TargetUpdateConfig(kind="periodic", fa=1, fq=1), safe,
                      entry.make_critic(), env.action_spec)
    for _ in range(2):
        learner.update(transitions[:32].clone())
    lm = learner.loss_module
    assert made_once(lm, make) is None and learner.num_actor_updates == (2 if algo == "ddpg" else 1)
    value, actor = ((lm.loss_value, lm.loss_actor) if algo == "ddpg"
                    else (lm.value_loss, lm.actor_loss))
    torch.manual_seed(5)
    terms = module.compute_terms(lm, batch.clone(), update_actor=True)
    torch.manual_seed(5)
    critic, meta = value(batch.clone())
    assert torch.equal(terms.losses["critic"], critic)
    assert torch.equal(terms.losses["actor"], actor(batch.clone())[0])
    assert torch.equal(terms.td_error,
                       (meta["pred_value"] - meta["target_value"]).abs().reshape(-1, 32).amax(0))


def test_a_standing_module_refuses_a_parameter_set_that_does_not_fit(env):
    from buv.algorithms.standing import standing

    lm = _learner("ddpg", env).loss_module
    with pytest.raises(KeyError, match="lacks"):
        standing(lm.value_network, lm.value_network_params.exclude(("module", "state_embed")))
    with pytest.raises(KeyError, match="not in the module"):
        standing(lm.value_network, lm.actor_network_params)


@pytest.mark.parametrize("algo", ENTROPY_ALGOS)
def test_entropy_algorithms_tune_alpha_unless_fixed(algo, env, transitions):
    batch = transitions[:32].clone()
    tuned = _learner(algo, env)
    a0 = tuned.loss_module.log_alpha.detach().clone()
    for _ in range(5):
        m = tuned.update(batch)
    assert not torch.equal(a0, tuned.loss_module.log_alpha.detach())
    assert "alpha" in m and "loss_alpha" in m
    fixed = _learner(algo, env, fixed_alpha=True)
    a0 = fixed.loss_module.log_alpha.detach().clone()
    for _ in range(3):
        fixed.update(batch)
    assert torch.equal(a0, fixed.loss_module.log_alpha.detach())


@pytest.mark.parametrize("algo", ALGOS)
def test_same_seed_gives_identical_losses_over_200_updates(algo, env, transitions):
    def run():
        learner = _learner(algo, env, seed=7)
        torch.manual_seed(11)
        batch = transitions[:8].clone()
        hist = [learner.update(batch) for _ in range(200)]
        return torch.stack(hist)

    a, b = run(), run()
    for k in ("loss_critic", "loss_actor", "td_error_mean"):  # TD3's first loss_actor is NaN
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, equal_nan=True, msg=k)


@pytest.mark.parametrize("schedule", ["constant", "cosine"])  # a scheduled learner resumes on it
@pytest.mark.parametrize("algo", ALGOS)
def test_state_dict_round_trip_continues_identically(algo, schedule, env, transitions):
    batch = transitions[:16].clone()
    src = _learner(algo, env, seed=1, lr_schedule=schedule, total_updates=6)
    for _ in range(3):
        src.update(batch)
    dst = _learner(algo, env, seed=2, lr_schedule=schedule, total_updates=6)
    dst.load_state_dict(src.state_dict())
    assert dst.num_updates == 3
    torch.manual_seed(5)
    a = torch.stack([src.update(batch) for _ in range(3)])
    torch.manual_seed(5)
    b = torch.stack([dst.update(batch) for _ in range(3)])
    for k in a.keys():
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, equal_nan=True, msg=k)
    assert [o.param_groups[0]["lr"] for o in dst.optimizers.values()] == [
        o.param_groups[0]["lr"] for o in src.optimizers.values()]


def test_aux_loss_is_mean_squared_distance_to_pid_on_supervised_samples_only(env):
    """Our extension (not the paper's): aux_weight * ||pi(s) - a_pid||^2 on supervised rows."""
    learner = _learner("ddpg", env, aux_weight=1.0)
    obs = torch.randn(10, 6)
    supervised = torch.zeros(10, 1, dtype=torch.bool)
    supervised[:4] = True
    batch = TensorDict(observation=obs, pid_action=torch.full((10, 2), 0.5),
                       supervised=supervised, batch_size=[10])
    with torch.no_grad():
        a = learner.actor(TensorDict(observation=obs, batch_size=[10]))["action"]
        expected = ((a[:4] - 0.5) ** 2).sum(-1).mean()
        torch.testing.assert_close(learner.aux_loss(batch), expected)
        batch["supervised"] = torch.zeros(10, 1, dtype=torch.bool)
        assert learner.aux_loss(batch).item() == 0.0


def test_aux_loss_pulls_the_actor_towards_the_pid(env, transitions):
    batch = transitions[:32].clone()
    batch["pid_action"] = torch.full((32, 2), 0.5)
    batch["supervised"] = torch.ones(32, 1, dtype=torch.bool)
    learner = _learner("ddpg", env, aux_weight=10.0)
    first = learner.update(batch)["loss_aux"]
    for _ in range(30):
        last = learner.update(batch)["loss_aux"]
    assert last < 0.5 * first


@pytest.mark.parametrize("algo", ALGOS)
def test_grad_clipping_reports_norms_and_keeps_metric_keys_stable(algo, env, transitions):
    learner = _learner(algo, env, max_grad_norm=1e-3)
    batch = transitions[:16].clone()
    first, second = learner.update(batch), learner.update(batch)
    assert set(first.keys()) == set(second.keys())
    assert second["grad_norm_critic"] > 0


@pytest.mark.parametrize("algo", ALGOS)
def test_invalid_config_is_rejected_before_building(algo, env):
    with pytest.raises(ValueError, match=r"^algo\.critic_lr=-0\.001 is not allowed"):
        load_config({"algo": {"name": algo, "critic_lr": -1e-3}})


def test_a_config_of_another_algorithm_is_rejected(env):
    first, other = ALGOS[0], ALGOS[1]
    cfg = get_algorithm(other).config(name=first)
    with pytest.raises(ValueError, match=rf"algo.name='{first}'.*algo={first}"):
        get_algorithm(first).check(cfg)


@pytest.mark.parametrize("algo", ALGOS)
def test_optimizer_groups_train_every_trainable_parameter_exactly_once(algo, env, transitions):
    learner = _learner(algo, env)
    grouped = [id(p) for params in learner.params.values() for p in params]
    assert len(grouped) == len(set(grouped))
    trainable = {id(p) for p in learner.loss_module.parameters() if p.requires_grad}
    assert set(grouped) == trainable
    assert set(learner.optimizers) == set(learner.params) >= {"actor", "critic"}
    m = learner.update(transitions[:16].clone())  # every group's term is a logged loss
    assert {f"loss_{term}" for term in learner.optimizers} <= set(m.keys())


@pytest.mark.parametrize("algo", ALGOS)
def test_every_update_moves_the_critics_and_td_error_is_the_absolute_td_error(algo, env,
                                                                                 transitions):
    learner = _learner(algo, env)
    lm = learner.loss_module
    before = [p.detach().clone() for p in learner.params["critic"]]
    batch = transitions[:32].clone()
    learner.update(batch)
    assert any(not torch.equal(b, p) for b, p in zip(before, learner.params["critic"], strict=True))
    assert (batch["td_error"] >= 0).all() and batch["td_error"].max() < 1e3
    targets = [k for k, _ in lm.named_children() if k.startswith("target_")]  # as SoftUpdate finds them
    assert bool(targets) == get_algorithm(algo).target_networks
    assert (learner.target_updater is None) == (not get_algorithm(algo).target_networks)


def test_redq_keeps_an_ensemble_and_crossq_batch_norm_statistics_move(env, transitions):
    redq = _learner("redq", env)
    assert redq.loss_module.qvalue_network_params.batch_size[0] == 10
    crossq = _learner("crossq", env)
    stats = [v for k, v in crossq.loss_module.qvalue_network_params.items(True, True)
             if k[-1] == "running_mean"]
    assert stats
    before = [s.clone() for s in stats]
    crossq.update(transitions[:32].clone())
    assert all(not torch.equal(b, s) for b, s in zip(before, stats, strict=True))


@pytest.mark.parametrize("schedule,expected", [
    ("constant", [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]),
    ("linear", [1.0, 0.8, 0.6, 0.4, 0.2, 0.2]),  # lr_final 0.2 at update 5, and after
    ("cosine", [1.0, 1 - 0.8 * (1 - 0.5**0.5) / 2, 0.6, 1 - 0.8 * (1 + 0.5**0.5) / 2, 0.2, 0.2]),
])
def test_learning_rate_schedules_decay_every_optimizer_to_lr_final(schedule, expected, env,
                                                                  transitions):
    learner = _learner("sac", env, total_updates=5, lr_schedule=schedule, lr_final=0.2,
                       actor_lr=3e-4, critic_lr=1e-3, alpha_lr=2e-3)
    base = {"actor": 3e-4, "critic": 1e-3, "alpha": 2e-3}
    assert set(learner.optimizers) == set(base)
    for factor in expected:
        learner.update(transitions[:16].clone())
        for term, opt in learner.optimizers.items():
            assert opt.param_groups[0]["lr"] == pytest.approx(base[term] * factor), (term, factor)


def test_a_schedule_needs_the_run_length_and_its_values_are_checked(env):
    with pytest.raises(ValueError, match="total_updates"):
        _learner("ddpg", env, lr_schedule="linear")
    for key, value in (("lr_schedule", "step"), ("lr_final", 1.5), ("lr_final", -0.1)):
        with pytest.raises(ConfigError, match=rf"^algo\.{key}="):
            load_config({"algo": {key: value}})



@pytest.mark.parametrize("algo", ALGOS)
def test_batched_critic_ensemble_trains_bit_for_bit_as_torchrls_vmap(algo, env, transitions,
                                                                     monkeypatch):
    """Where the critic ensemble is called as one batched forward (``buv.algorithms.ensemble``:
    TD3, SAC, REDQ, CrossQ's batch-normalised critics too; DDPG has none), four updates leave
    every parameter, target, running statistic and optimizer-visible tensor of the loss equal,
    bit for bit, to the same updates by TorchRL alone: the loss's own vmapped callers and, for the
    terms computed on tensors, its own ``forward`` (no critic offers an ensemble forward there);
    a tensordict of another batch shape goes to vmap."""
    import buv.algorithms.ensemble as ensemble
    from buv.algorithms.ensemble import CALLERS

    def run():
        learner = _learner(algo, env)
        lm = learner.loss_module
        replaced = [n for n in CALLERS
                    if getattr(getattr(lm, n, None), "__module__", "") == "buv.algorithms.ensemble"]
        torch.manual_seed(1)
        gen = torch.Generator().manual_seed(2)
        for _ in range(4):
            learner.update(transitions[torch.randint(len(transitions), (32,), generator=gen)])
        return replaced, lm.state_dict()

    replaced, batched = run()
    lm = _learner(algo, env).loss_module
    has_callers = any(hasattr(lm, n) for n in CALLERS)
    assert bool(replaced) == has_callers
    assert bool(replaced) == (algo in ("td3", "sac", "redq", "crossq"))  # the registry today
    with monkeypatch.context() as m:
        m.setattr(ensemble, "ensemble_forward_of", lambda loss: None)
        none, vmapped = run()
    assert not none
    assert batched.keys() == vmapped.keys()
    for k in batched:
        assert torch.equal(batched[k], vmapped[k]), k
    if replaced:
        name = replaced[0]
        ref = _learner(algo, env).loss_module
        ref._make_vmap()
        E = lm.num_qvalue_nets
        odd = transitions[:24].select("observation", "action").reshape(4, 6)  # [4, 6]: not its shape
        if CALLERS[name] == 1:  # N0 takes a [B] batch; a [4, 6] one is vmap's
            args = (odd, lm.qvalue_network_params)
        else:  # 00 takes [E, B]; an [E, 4, 6] one is vmap's
            args = (odd.expand(E, 4, 6), lm.qvalue_network_params)
        got = getattr(lm, name)(*args)["state_action_value"]
        want = getattr(ref, name)(*args)["state_action_value"]
        assert got.shape == want.shape == (E, 4, 6, 1) and torch.equal(got, want)
