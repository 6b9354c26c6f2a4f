"""The run's named random streams: distinct, stable, independent of the order they are asked for."""

import pytest
import torch

from buv.seeding import RunSeeds, stream_seed

NAMES = ["env", "exploration", "supervision", "state_disturbance", "control_disturbance",
         "push", "replay", "warmup", "validation", "test"]


def test_streams_of_one_run_and_across_neighbouring_seeds_never_collide():
    seeds = {stream_seed(s, n) for s in range(50) for n in NAMES}
    assert len(seeds) == 50 * len(NAMES)


def test_stream_seed_depends_only_on_seed_and_name():
    a, b = RunSeeds(7), RunSeeds(7)
    assert [a.seed(n) for n in NAMES] == [b.seed(n) for n in reversed(NAMES)][::-1]
    assert a.seed("env") != RunSeeds(8).seed("env")
    assert 0 <= a.seed("env") < 2**63


def test_generators_replay_their_stream():
    s = RunSeeds(3)
    x = torch.rand(5, generator=s.torch_generator("replay"))
    assert torch.equal(x, torch.rand(5, generator=s.torch_generator("replay")))
    assert not torch.equal(x, torch.rand(5, generator=s.torch_generator("env")))
    assert s.numpy_generator("a").random() == s.numpy_generator("a").random()


@pytest.mark.parametrize("bad", [-1, 1.5, "0", True, None])
def test_bad_seed_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match="seed="):
        RunSeeds(bad)
