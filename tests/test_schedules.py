"""Eq. 20's decaying noise and eq. 18's supervision probability, and their checkpointing."""

import math

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.envs.utils import ExplorationType, set_exploration_type

import buv
from buv.control import PIDConfig, PIDSupervisor
from buv.models import make_actor
from buv.policy import (
    DecayingGaussianNoise,
    ExplorationConfig,
    SupervisionConfig,
    SupervisionMixer,
    make_exploration_policy,
)

torch.set_num_threads(1)
N = 20_000  # vehicles, for measured frequencies


def _actions(n: int = N, value: float = 0.0) -> TensorDict:
    return TensorDict(action=torch.full((n, 2), value),
                      pid_action=torch.full((n, 2), 0.5), batch_size=[n])


def _stub_pid() -> TensorDictModule:
    """Stands in for the PID supervisor: writes a constant ``pid_action``."""
    return TensorDictModule(lambda obs: torch.full_like(obs[..., :2], 0.5),
                            in_keys=["observation"], out_keys=["pid_action"])


def test_noise_std_follows_the_closed_form_and_its_floor():
    noise = DecayingGaussianNoise(c0=0.3, decay=0.99, floor=0.1)
    t = 0
    for target in (0, 10, 50, 109, 110, 200, 10_000):
        noise.advance(frames=target - t)
        t = target
        expected = max(0.3 * 0.99**t, 0.1)
        assert noise.std().item() == pytest.approx(expected, rel=1e-6), t
    assert noise.std().item() == pytest.approx(0.1, abs=1e-7)  # floor reached and held


def test_noise_has_the_scheduled_std_and_is_clipped_to_the_unit_box():
    noise = DecayingGaussianNoise(c0=0.3, decay=0.99, floor=0.1, seed=0)
    noise.advance(frames=40)  # c_t = 0.3 * 0.99^40 = 0.2011
    out = noise(_actions())["action"]
    assert out.std().item() == pytest.approx(0.3 * 0.99**40, rel=0.03)
    assert out.mean().abs().item() < 0.01
    near_edge = noise(_actions(value=0.95))["action"]
    assert near_edge.max() <= 1.0 and near_edge.min() >= -1.0
    assert (near_edge == 1.0).any()


def test_noise_is_off_under_deterministic_exploration():
    noise = DecayingGaussianNoise(c0=0.3, decay=0.99, floor=0.1)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = noise(_actions(n=100, value=0.2))["action"]
    assert torch.equal(out, torch.full((100, 2), 0.2))


def test_schedule_unit_episodes_counts_episodes_not_frames():
    noise = DecayingGaussianNoise(c0=0.3, decay=0.5, floor=0.0, unit="episodes")
    noise.advance(frames=1000, episodes=torch.tensor(2))
    assert noise.t.item() == 2
    assert noise.std().item() == pytest.approx(0.075)


@pytest.mark.parametrize("t", [0, 200, 700, 2000, 4000])
def test_measured_fraction_of_supervised_actions_follows_pro_t(t):
    mixer = SupervisionMixer(pro0=1.0, decay=0.999, floor=0.01, seed=t)
    mixer.advance(frames=t)
    pro_t = 0.999**t
    assert mixer.pro_t().item() == pytest.approx(pro_t, rel=1e-6)
    sup = mixer(_actions())["supervised"]
    assert sup.shape == (N, 1) and sup.dtype == torch.bool
    sigma = math.sqrt(pro_t * (1 - pro_t) / N)
    assert abs(sup.float().mean().item() - pro_t) <= 4 * sigma + 1e-9


def test_unit_steps_counts_the_control_steps_of_the_loop_as_eq_18_reads():
    """Eq. 18 per training step: 16 vehicles stepping n times advance t by n, not by 16 n."""
    mixer = SupervisionMixer(pro0=1.0, decay=0.999, floor=0.01, unit="steps", seed=0)
    mixer.advance(frames=16 * 4064, episodes=30, steps=4064)  # 65,024 frames of 16 vehicles
    assert mixer.t.item() == 4064
    assert mixer.pro_t().item() == pytest.approx(0.999**4064, rel=1e-6)  # 0.017
    per_frame = SupervisionMixer(pro0=1.0, decay=0.99997, floor=0.01, unit="frames")
    per_frame.advance(frames=16 * 4064, episodes=30, steps=4064)  # today's default: 0.142
    assert per_frame.pro_t().item() == pytest.approx(0.99997**65024, rel=1e-6)
    mixer.advance(frames=16 * 539, steps=539)  # 4,603 steps: below the floor, supervision over
    assert mixer.pro_t().item() < 0.01 < 0.999**4602
    assert not mixer(_actions())["supervised"].any()


def test_the_per_step_supervision_option_is_eq_18s_schedule():
    from hydra import compose, initialize_config_module

    from buv.conf import CONFIG_MODULE
    from buv.config import load_config

    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        cfg = load_config(compose(config_name="config", overrides=["supervision=pid_per_step"]))
    s = cfg.supervision
    assert (s.enabled, s.pro0, s.decay, s.floor, s.unit) == (True, 1.0, 0.999, 0.01, "steps")
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        today = load_config(compose(config_name="config", overrides=["supervision=pid"]))
    assert (today.supervision.decay, today.supervision.unit) == (0.99997, "frames")


def test_supervision_stops_once_pro_t_is_below_the_floor_on_the_draw():
    mixer = SupervisionMixer(pro0=1.0, decay=0.999, floor=0.01)
    mixer.advance(frames=5000)  # PRO_t = 0.0067 < 0.01 <= max(rand, 0.01)
    assert not mixer(_actions())["supervised"].any()


def test_supervised_vehicles_execute_the_pid_action_and_the_others_the_actor_action():
    mixer = SupervisionMixer(pro0=0.5, decay=1.0, floor=0.01, seed=1)
    td = mixer(_actions(n=1000, value=-0.3))
    sup = td["supervised"].squeeze(-1)
    assert 0 < sup.sum() < 1000
    assert torch.all(td["action"][sup] == 0.5) and torch.all(td["action"][~sup] == -0.3)


def test_deterministic_mode_passes_the_actor_action_and_marks_nothing_supervised():
    mixer = SupervisionMixer(pro0=1.0, decay=1.0, floor=0.01)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = mixer(_actions(n=100, value=-0.3))
    assert not td["supervised"].any()
    assert torch.all(td["action"] == -0.3)


def test_disabled_supervision_still_writes_supervised_false_without_a_pid():
    actor = make_actor()
    policy, schedules = make_exploration_policy(
        actor, ExplorationConfig(kind="none"), SupervisionConfig(enabled=False))
    td = policy(TensorDict(observation=torch.randn(8, 6), batch_size=[8]))
    assert not td["supervised"].any()
    m = schedules.metrics()
    assert m["pro_t"].item() == 0.0 and m["noise_std"].item() == 0.0


def test_enabled_supervision_without_a_pid_is_an_error():
    with pytest.raises(ValueError, match="PID"):
        make_exploration_policy(make_actor(), ExplorationConfig(), SupervisionConfig())


def test_policy_order_is_actor_noise_pid_mixer_and_pid_actions_are_not_noised():
    actor = make_actor()
    policy, _ = make_exploration_policy(actor, ExplorationConfig(c0=0.3, floor=0.3),
                                        SupervisionConfig(pro0=1.0), _stub_pid(), seed=0)
    td = policy(TensorDict(observation=torch.randn(64, 6), batch_size=[64]))
    assert td["supervised"].all()
    assert torch.all(td["action"] == 0.5)  # PRO_0 = 1: every vehicle executes the PID exactly


def test_schedules_checkpoint_restores_counters_and_random_streams():
    def build():
        torch.manual_seed(0)
        return make_exploration_policy(make_actor(), ExplorationConfig(),
                                       SupervisionConfig(pro0=0.5, decay=0.999), _stub_pid(),
                                       seed=3)

    obs = TensorDict(observation=torch.randn(256, 6), batch_size=[256])
    policy, schedules = build()
    schedules.advance(frames=123, episodes=4)
    policy(obs.clone())
    state = schedules.state_dict()
    expected = policy(obs.clone())
    expected_metrics = schedules.metrics()
    schedules.advance(frames=1000)
    assert state["noise"]["t"].item() == 123  # a snapshot, not a view of the live counter

    policy2, schedules2 = build()
    policy2(obs.clone())  # consume some randomness: the load must rewind it
    schedules2.load_state_dict(state)
    got = policy2(obs.clone())
    assert torch.equal(got["action"], expected["action"])
    assert torch.equal(got["supervised"], expected["supervised"])
    for k, v in schedules2.metrics().items():
        assert torch.equal(v, expected_metrics[k])


def test_full_policy_on_the_env_with_the_real_pid_marks_executed_actions():
    pid = PIDSupervisor(PIDConfig(), control_dt=0.25, workspace_center=(0.4, 0.0))
    env = buv.make_env(4, seed=0, transforms=[pid.make_primer()])
    torch.manual_seed(0)
    policy, schedules = make_exploration_policy(
        make_actor(action_spec=env.action_spec), ExplorationConfig(),
        SupervisionConfig(pro0=1.0), pid, seed=0)
    td = env.rollout(6, policy, break_when_any_done=False)
    assert td["supervised"].shape == (4, 6, 1) and td["supervised"].all()
    assert torch.equal(td["action"], td["pid_action"])
    schedules.advance(frames=10**7)
    td = env.rollout(6, policy, break_when_any_done=False)
    assert not td["supervised"].any()


def test_schedule_configs_reject_bad_values_naming_the_key():
    with pytest.raises(ValueError, match="exploration.unit"):
        ExplorationConfig(unit="updates").validate()
    with pytest.raises(ValueError, match="exploration.decay"):
        ExplorationConfig(decay=1.5).validate()
    with pytest.raises(ValueError, match="supervision.pro0"):
        SupervisionConfig(pro0=1.5).validate()
    with pytest.raises(ValueError, match="exploration.kind"):
        ExplorationConfig(kind="ou").validate()
