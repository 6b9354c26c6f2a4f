"""The Fig. 4 networks: exact layers, activations, output range, the stochastic actor's
deterministic mode, the batch-normalised critic option."""

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

import buv
from buv.models import FusionCritic, ModelConfig, make_actor, make_critic

torch.set_num_threads(1)


def _layers(seq: nn.Sequential) -> list[tuple]:
    out = []
    for m in seq:
        if isinstance(m, nn.Linear):
            out.append(("Linear", m.in_features, m.out_features))
        else:
            out.append((type(m).__name__,))
    return out


FIG4A = [("Linear", 6, 200), ("ReLU6",), ("Linear", 200, 200), ("ReLU6",),
         ("Linear", 200, 10), ("ReLU",)]


def test_deterministic_actor_has_fig4a_layers_and_tanh_output():
    actor = make_actor()
    assert _layers(actor.module) == FIG4A + [("Linear", 10, 2), ("Tanh",)]


def test_stochastic_actor_uses_the_same_trunk_with_loc_and_scale_head():
    actor = make_actor(stochastic=True)
    net = actor.module[0].module  # TensorDictModule(observation -> loc, scale)
    assert _layers(net[0]) == FIG4A + [("Linear", 10, 4)]
    assert type(net[1]).__name__ == "NormalParamExtractor"


def test_critic_has_fig4b_layers_with_summed_state_and_action_embeddings():
    critic = make_critic()
    net = critic.module
    assert isinstance(net, FusionCritic)
    assert (net.state_embed.in_features, net.state_embed.out_features) == (6, 200)
    assert (net.action_embed.in_features, net.action_embed.out_features) == (2, 200)
    assert isinstance(net.fuse_act, nn.ReLU6)
    assert _layers(net.head) == [("Linear", 200, 200), ("ReLU6",), ("Linear", 200, 10),
                                 ("ReLU",), ("Linear", 10, 1)]  # linear output, no activation
    s, a = torch.randn(5, 6), torch.rand(5, 2) * 2 - 1
    manual = net.head(torch.clamp(net.state_embed(s) + net.action_embed(a), 0, 6))
    out = critic(TensorDict(observation=s, action=a, batch_size=[5]))["state_action_value"]
    assert out.shape == (5, 1)
    torch.testing.assert_close(out, manual)


@pytest.mark.parametrize("stochastic", [False, True])
def test_actor_outputs_stay_in_unit_box_even_for_huge_inputs(stochastic):
    torch.manual_seed(0)
    actor = make_actor(stochastic=stochastic)
    obs = torch.randn(512, 6) * 100
    for mode in (ExplorationType.RANDOM, ExplorationType.DETERMINISTIC):
        with set_exploration_type(mode):
            a = actor(TensorDict(observation=obs, batch_size=[512]))["action"]
        assert a.shape == (512, 2)
        assert a.abs().max() <= 1.0


def test_stochastic_deterministic_action_is_tanh_of_loc_and_random_action_samples():
    torch.manual_seed(0)
    actor = make_actor(stochastic=True)
    td = TensorDict(observation=torch.randn(64, 6), batch_size=[64])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        d1 = actor(td.clone())
        d2 = actor(td.clone())
    torch.testing.assert_close(d1["action"], d2["action"])
    torch.testing.assert_close(d1["action"], torch.tanh(d1["loc"]))
    with set_exploration_type(ExplorationType.RANDOM):
        r = actor(td.clone())["action"]
    assert not torch.allclose(r, d1["action"])


def test_actor_accepts_the_batched_env_action_spec():
    env = buv.make_env(4, seed=0)
    actor = make_actor(action_spec=env.action_spec)
    assert actor.spec["action"].shape == (2,)


def test_actor_rejects_an_action_spec_that_is_not_the_unit_box():
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        make_actor(action_spec=Bounded(low=-2.0, high=2.0, shape=(2,)))


def test_model_config_rejects_empty_hidden_layers():
    with pytest.raises(ValueError, match=r"^model\.actor_hidden=\[\] is not allowed"):
        ModelConfig(actor_hidden=[]).validate()



def test_batch_norm_critic_normalises_each_hidden_pre_activation_and_is_off_by_default():
    assert not any(isinstance(m, nn.BatchNorm1d) for m in make_critic().modules())
    net = make_critic(batch_norm=True).module
    assert isinstance(net.fuse_norm, nn.BatchNorm1d) and net.fuse_norm.momentum == 0.01
    assert _layers(net.head) == [("Linear", 200, 200), ("BatchNorm1d",), ("ReLU6",),
                                 ("Linear", 200, 10), ("BatchNorm1d",), ("ReLU",),
                                 ("Linear", 10, 1)]


def test_batch_norm_critic_uses_batch_statistics_in_training_and_running_ones_in_eval():
    torch.manual_seed(0)
    critic = make_critic(ModelConfig(batch_norm_momentum=1.0), batch_norm=True)
    s, a = torch.randn(64, 6) * 3 + 1, torch.rand(64, 2) * 2 - 1
    td = TensorDict(observation=s, action=a, batch_size=[64])
    critic.train()
    q_train = critic(td.clone())["state_action_value"]
    fused = critic.module.state_embed(s) + critic.module.action_embed(a)
    # momentum 1: the running statistics are exactly the last batch's
    torch.testing.assert_close(critic.module.fuse_norm.running_mean, fused.mean(0).detach())
    critic.eval()
    q_eval = critic(td.clone())["state_action_value"]
    assert q_train.shape == q_eval.shape == (64, 1)
    assert not torch.allclose(q_train, q_eval)  # running var is unbiased, batch var is not
    assert critic(td[:1].clone())["state_action_value"].shape == (1, 1)  # eval needs no batch


@pytest.mark.parametrize("stochastic", [False, True])
def test_zero_actor_output_starts_at_action_zero_keeps_the_other_layers_and_still_learns(stochastic):
    obs = torch.randn(32, 6) * 2
    torch.manual_seed(3)
    plain = make_actor(stochastic=stochastic)
    torch.manual_seed(3)
    zeroed = make_actor(ModelConfig(zero_actor_output=True), stochastic=stochastic)
    lin = lambda a: [m for m in a.modules() if isinstance(m, nn.Linear)]  # noqa: E731
    for p, z in zip(lin(plain)[:-1], lin(zeroed)[:-1], strict=True):  # same draws before it
        torch.testing.assert_close(p.weight, z.weight, rtol=0, atol=0)
    assert lin(plain)[-1].weight.abs().sum() > 0 and lin(zeroed)[-1].weight.abs().sum() == 0
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        a0 = zeroed(TensorDict(observation=obs, batch_size=[32]))["action"]
        assert torch.equal(a0, torch.zeros_like(a0))
        assert plain(TensorDict(observation=obs, batch_size=[32]))["action"].abs().min() > 0
    # a DDPG-style actor step on a Q that wants +0.5: the zeroed layer gets a gradient and moves
    opt = torch.optim.SGD(zeroed.parameters(), lr=0.1)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(2):
            a = zeroed(TensorDict(observation=obs, batch_size=[32]))["action"]
            opt.zero_grad()
            (a - 0.5).square().mean().backward()
            opt.step()
        a = zeroed(TensorDict(observation=obs, batch_size=[32]))["action"]
    assert (a > 0).all()


def test_model_config_rejects_a_zero_actor_output_that_is_not_a_bool():
    with pytest.raises(ValueError, match=r"^model\.zero_actor_output='yes' is not allowed.*true or false"):
        ModelConfig(zero_actor_output="yes").validate()


def test_critic_ensemble_forward_is_forward_under_each_stacked_parameter_set():
    """``ensemble_forward`` on E = 3 stacked parameter sets equals ``forward`` with each set
    swapped in, for a batch shared by the sets and for a batch per set; for the batch-normalised
    critic too, in training mode (each set's batch statistics, each set's running statistics
    moved as its own module's) and in evaluation mode (the running ones); a batch norm it has no
    rule for (momentum None: a cumulative average) is refused."""
    torch.manual_seed(0)
    critics = [make_critic() for _ in range(3)]
    net = critics[0].module
    stacked = torch.stack([TensorDict.from_module(c.module) for c in critics])
    s, a = torch.randn(5, 6), torch.rand(5, 2) * 2 - 1
    shared = net.ensemble_forward(stacked, s, a)
    per_set = net.ensemble_forward(stacked, s.expand(3, 5, 6), a.expand(3, 5, 2))
    assert shared.shape == per_set.shape == (3, 5, 1)
    for e, c in enumerate(critics):
        torch.testing.assert_close(shared[e], c.module(s, a))
        torch.testing.assert_close(per_set[e], c.module(s, a))
    assert net.supports_ensemble_forward

    bns = [make_critic(ModelConfig(batch_norm_momentum=0.3), batch_norm=True).module
           for _ in range(3)]
    stacked = torch.stack([TensorDict.from_module(m) for m in bns]).clone()
    bn = bns[0]
    assert bn.supports_ensemble_forward
    for training in (True, False):
        bn.train(training)
        got = bn.ensemble_forward(stacked, s, a)
        for e, m in enumerate(bns):
            m.train(training)
            torch.testing.assert_close(got[e], m(s, a))
            for key, value in TensorDict.from_module(m).items(True, True):
                torch.testing.assert_close(stacked[e][key], value, msg=str(key))
    assert int(stacked["fuse_norm", "num_batches_tracked"][0]) == 1
    assert not torch.equal(stacked["fuse_norm", "running_mean"][0],
                           stacked["fuse_norm", "running_mean"][1])
    bn.fuse_norm.momentum = None
    assert not bn.supports_ensemble_forward
    with pytest.raises(ValueError, match="momentum=None"):
        bn.ensemble_forward(stacked, s, a)
