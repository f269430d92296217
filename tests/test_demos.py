"""Demonstrations (locomimic.rl.demos, locomimic.rl.demo_mixing): the file, its checks, the sources, the
pre-filled buffer, the batch share and the behaviour-cloning term of SAC / MeanSAC / TD-MPC2 (toy env, CPU)."""

from __future__ import annotations

import pytest
import torch
import yaml
from toy_envs import PointMassEnv

from locomimic.agents.sac import SacCfg, SacRunner
from locomimic.agents.tdmpc2 import TdMpc2Cfg, TdMpc2Runner
from locomimic.rl import ReplayBuffer, Transition
from locomimic.rl.demo_config import DemosCfg
from locomimic.rl.demo_mixing import DemoMixer, prefill
from locomimic.rl.demos import Demonstrations, DemoSpec, collect, load_source
from locomimic.rl.schedule import Anneal
from locomimic.utils.config import ConfigError

pytestmark = pytest.mark.usefixtures("single_thread")

SAC_SMALL = dict(actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32], batch_size=64, buffer_capacity_per_env=256,
                 learning_starts=2, log_interval=1000, save_interval=1000)  # fmt: skip
TDMPC2_SMALL = dict(latent_dim=32, enc_dim=64, mlp_dim=64, num_bins=51, horizon=3, batch_size=32, updates_per_collect=2,
                    mppi_iterations=2, num_samples=32, num_pi_trajs=4, num_elites=4, explore_envs=2, seed_iterations=4,
                    buffer_size=10_000, log_interval=1000, save_interval=1000, plan=False)  # fmt: skip


def expert(obs) -> torch.Tensor:
    """A PD controller to the goal: what the point mass's demonstrations show."""
    pos, vel, goal = obs["policy"][:, :2], obs["policy"][:, 2:4], obs["policy"][:, 4:6]
    return (2.0 * (goal - pos) - 1.0 * vel).clamp(-1.0, 1.0)


def point_mass_demos(num_envs: int = 4, transitions: int = 200, episode: int = 20) -> Demonstrations:
    env = PointMassEnv(num_envs, seed=7, max_episode_length=episode)
    return collect(env, expert, transitions, task="PointMass", source="pd expert")


# --- the file ---


def test_a_demonstrations_file_round_trips(tmp_path):
    demos = point_mass_demos()
    assert (demos.steps, demos.num_worlds, len(demos)) == (50, 4, 200)
    assert demos.obs_dims == {"policy": 6, "critic": 8} and demos.num_actions == 2
    assert bool(demos.truncated.any()), "20-step episodes end inside the 50 steps recorded"
    back = Demonstrations.load(demos.save(tmp_path / "demos.npz"))
    for key in ("action", "reward", "terminated", "truncated"):
        assert torch.equal(getattr(back, key), getattr(demos, key)), key
    for group in ("policy", "critic"):
        assert torch.equal(back.obs[group], demos.obs[group]) and torch.equal(back.next_obs[group], demos.next_obs[group])
    assert (back.task, back.source, back.step_dt) == ("PointMass", "pd expert", 0.1)


def test_recorded_transitions_are_what_the_env_did():
    """The recorded action is the executed one (noise included) and next_obs follows it: replaying the
    actions in a fresh env of the same seed gives the same observations and rewards."""
    demos = collect(PointMassEnv(3, seed=7, max_episode_length=20), expert, 90, action_noise=0.3,
                    generator=torch.Generator().manual_seed(0))  # fmt: skip
    assert not torch.allclose(demos.action, expert(demos.obs.view(-1)).view(demos.action.shape))
    env = PointMassEnv(3, seed=7, max_episode_length=20)
    env.record_final_obs = True
    obs, _ = env.reset()
    for t in demos:
        assert torch.equal(obs["policy"], t.obs["policy"])
        obs, reward, terminated, truncated, extras = env.step(t.action)
        assert torch.equal(reward, t.reward) and torch.equal(extras["final_obs"]["critic"], t.next_obs["critic"])
        assert torch.equal(terminated, t.terminated) and torch.equal(truncated, t.truncated)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (DemoSpec("Cartpole", {"policy": 6}, 2), "recorded for task 'PointMass', expected 'Cartpole'"),
        (DemoSpec("PointMass", {"policy": 7}, 2), "observation group 'policy' is 6 wide, expected 7"),
        (DemoSpec("PointMass", {"proprio": 6}, 2), "no observation group 'proprio'"),
        (DemoSpec("PointMass", {"policy": 6}, 3), "actions are 2 wide, expected 3"),
        (DemoSpec("", {"policy": 6}, 2, env_cfg="my_tasks.WalkerCfg"), "recorded in an env of (unknown), expected my_tasks.WalkerCfg"),
    ],
    ids=["task", "width", "group", "actions", "env-config"],
)
def test_a_file_of_another_task_or_width_is_refused_in_one_line(tmp_path, spec, message):
    path = point_mass_demos().save(tmp_path / "demos.npz")
    with pytest.raises(ConfigError) as e:
        Demonstrations.load(path, spec)
    assert message in str(e.value) and str(path) in str(e.value) and "\n" not in str(e.value)


def test_a_file_that_is_not_demonstrations_is_refused(tmp_path):
    import numpy as np

    np.savez(tmp_path / "other.npz", obs=np.zeros((3, 11)))
    with pytest.raises(ConfigError, match="not a locomimic-demos file"):
        Demonstrations.load(tmp_path / "other.npz")
    with pytest.raises(ConfigError, match="no such file"):
        Demonstrations.load(tmp_path / "missing.npz")


def test_the_runner_refuses_a_file_of_another_width_before_training(tmp_path):
    path = point_mass_demos().save(tmp_path / "demos.npz")
    cfg = SacCfg(**SAC_SMALL, demos={"source": str(path), "task": "PointMass"})

    class WiderCritic(PointMassEnv):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.observation_dims = {"policy": 6, "critic": 9}

    runner = SacRunner(WiderCritic(4), cfg, logger_backend="none")  # eval / play / export read no demonstrations
    with pytest.raises(ConfigError, match="'critic' is 8 wide, expected 9"):
        runner.prepare()  # the first collect / update / learn, before any training step


def test_demos_config_names_an_unknown_key_and_needs_a_source_for_bc():
    with pytest.raises(KeyError, match="bogus"):
        SacCfg.from_dict({"demos": {"source": "d.npz", "bogus": 1}})
    with pytest.raises(ConfigError, match="need demonstrations"):
        DemosCfg(bc_coef=1.0)
    with pytest.raises(ConfigError, match="only TD-MPC2 pre-trains"):
        SacCfg(demos={"source": "d.npz", "pretrain_updates": 5})


# --- the policy sources ---


def _trained_sac(tmp_path) -> SacRunner:
    runner = SacRunner(PointMassEnv(4, seed=0, max_episode_length=20), SacCfg(**SAC_SMALL), log_dir=tmp_path,
                       logger_backend="none")  # fmt: skip
    runner.learn(4)
    return runner


def test_an_onnx_policy_and_a_run_folder_are_rolled_out_as_trained(tmp_path):
    runner = _trained_sac(tmp_path)
    runner.export_onnx(tmp_path / "policy.onnx")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"task": "PointMass", "agent_choice": "sac",
                                                          "agent": runner.cfg.to_dict()}))  # fmt: skip
    spec = DemoSpec("PointMass", {"policy": 6, "critic": 8}, 2)
    for source in (tmp_path / "policy.onnx", tmp_path):
        demos = load_source(source, PointMassEnv(4, seed=3, max_episode_length=20), spec, num_transitions=40)
        assert len(demos) == 40
        expected = runner.act(demos.obs.view(-1), deterministic=True).view(demos.action.shape)
        torch.testing.assert_close(demos.action, expected, atol=1e-5, rtol=0)
    with pytest.raises(ConfigError, match="a run of task 'PointMass', expected 'Cartpole'"):
        load_source(tmp_path, PointMassEnv(4), DemoSpec("Cartpole", {"policy": 6}, 2), num_transitions=8)
    with pytest.raises(ConfigError, match="expected a demonstrations file"):
        load_source(tmp_path / "nothing.pt", PointMassEnv(4), spec, num_transitions=8)


# --- the pre-filled buffer and the batch share ---


def test_prefill_lays_the_worlds_end_to_end_and_windows_never_cross_a_seam():
    demos = point_mass_demos(num_envs=3, transitions=60, episode=100)  # 20 steps x 3 worlds, no episode ends
    assert not (demos.truncated | demos.terminated).any()
    buffer = ReplayBuffer(64, 4, demos.obs_dims, 2, horizon=3)
    assert prefill(buffer, demos) == 15  # 60 transitions over 4 columns
    stream = demos.action.transpose(0, 1).reshape(-1, 2)  # world 0's steps, then world 1's ...
    assert torch.equal(buffer.action[:15].transpose(0, 1).reshape(-1, 2), stream)
    seams = buffer.truncated[:15] | buffer.terminated[:15]
    assert seams[-1].all(), "every column's last step ends its piece"
    assert seams.transpose(0, 1).reshape(-1)[[19, 39]].all(), "every world's last step ends its trajectory"
    windows = buffer.sample_windows(512, torch.Generator().manual_seed(0))
    assert not windows.terminated[:-1].any()
    for w in range(64):  # a window's actions are consecutive steps of one demo world
        actions = windows.action[:, w]
        rows = [int((stream == a).all(-1).nonzero()[0]) for a in actions]
        assert rows == list(range(rows[0], rows[0] + 3)) and rows[0] // 20 == rows[-1] // 20


def _marked_buffer(num_envs: int, steps: int, reward: float, horizon: int | None = None) -> ReplayBuffer:
    """A buffer whose every reward is ``reward``: the source of a sampled row is visible in it."""
    buffer = ReplayBuffer(steps, num_envs, {"policy": 6}, 2, horizon=horizon)
    for _ in range(steps):
        td = {"policy": torch.randn(num_envs, 6)}
        buffer.add(Transition(td, torch.zeros(num_envs, 2), torch.full((num_envs,), reward), td,
                              torch.zeros(num_envs, dtype=torch.bool), torch.zeros(num_envs, dtype=torch.bool)))  # fmt: skip
    return buffer


def test_the_demo_share_of_a_batch_follows_the_schedule():
    demos = point_mass_demos()
    demos.reward.fill_(-1.0)  # demo rows are the ones with reward -1
    demos.obs, demos.next_obs = demos.obs.select("policy"), demos.next_obs.select("policy")
    for shape in ("linear", "exponential"):
        cfg = DemosCfg(source="d.npz", batch_fraction=0.5, fraction_updates=40, fraction_schedule=shape)
        mixer = DemoMixer(demos, cfg, batch_size=64, device="cpu", horizon=3)
        replay = _marked_buffer(4, 32, 1.0, horizon=3)
        share = Anneal(0.5, 40, shape)
        for update in (0, 1, 10, 25, 39, 40, 100):
            batch, bc, beta = mixer.sample(update, replay)
            windows, _, _ = mixer.sample_windows(update, replay)
            expected = round(share(update) * 64)
            assert mixer.demo_rows(update) == expected
            assert int((batch.reward == -1).sum()) == expected and len(batch.reward) == 64
            assert int((windows.reward[0] == -1).sum()) == expected and windows.reward.shape == (3, 64)
            assert bc is None and beta == 0.0  # bc_coef 0: no behaviour-cloning rows
        assert mixer.demo_rows(0) == 32 and mixer.demo_rows(40) == 0


def test_a_floor_keeps_a_share_of_demonstrations_in_every_batch_once_annealed():
    demos = point_mass_demos()
    demos.reward.fill_(-1.0)
    demos.obs, demos.next_obs = demos.obs.select("policy"), demos.next_obs.select("policy")
    cfg = DemosCfg(source="d.npz", batch_fraction=0.5, fraction_updates=40, batch_fraction_end=0.125)
    mixer = DemoMixer(demos, cfg, batch_size=64, device="cpu")
    replay = _marked_buffer(4, 32, 1.0)
    assert [mixer.demo_rows(u) for u in (0, 20, 40, 1000)] == [32, 20, 8, 8]  # 0.5 -> 0.3125 -> 0.125 for good
    assert int((mixer.sample(1000, replay)[0].reward == -1).sum()) == 8
    assert Anneal(1.0, 10, "exponential", end=0.25)(10) == 0.25 and Anneal(1.0, 0, end=0.5)(0) == 0.5
    with pytest.raises(ConfigError, match="batch_fraction_end <= batch_fraction"):
        DemosCfg(source="d.npz", batch_fraction=0.25, batch_fraction_end=0.5)


def test_bc_rows_are_drawn_while_beta_is_on_even_after_the_share_reached_zero():
    demos = point_mass_demos()
    demos.obs, demos.next_obs = demos.obs.select("policy"), demos.next_obs.select("policy")
    cfg = DemosCfg(source="d.npz", batch_fraction=0.25, fraction_updates=10, bc_coef=2.0, bc_updates=20)
    mixer = DemoMixer(demos, cfg, batch_size=64, device="cpu")
    replay = _marked_buffer(4, 32, 1.0)
    _, bc, beta = mixer.sample(15, replay)
    assert mixer.demo_rows(15) == 0 and beta == pytest.approx(2.0 * (1 - 15 / 20)) and len(bc.reward) == 16
    assert mixer.sample(20, replay)[1] is None


def test_sac_runner_logs_the_annealed_share_and_beta(tmp_path):
    path = point_mass_demos().save(tmp_path / "demos.npz")
    cfg = SacCfg(**SAC_SMALL, demos={"source": str(path), "batch_fraction": 0.5, "fraction_updates": 8,
                                     "bc_coef": 1.0, "bc_updates": 8})  # fmt: skip
    runner = SacRunner(PointMassEnv(4, seed=0, max_episode_length=20), cfg, logger_backend="none")
    assert runner.buffer.steps_per_env == 0, "a rebuilt runner (eval, play, export) reads no demonstrations"
    runner.prepare()  # what the first collect / update / learn does
    assert runner.buffer.steps_per_env == 50, "pre-filled: 200 transitions over 4 envs"
    runner.collect()
    first = {k: float(v) for k, v in runner.update().items()}  # updates 0..3: updates begin at once
    assert first["demos/fraction"] == pytest.approx((32 + 28 + 24 + 20) / 4 / 64)
    assert first["demos/bc_coef"] == pytest.approx((1 + 0.875 + 0.75 + 0.625) / 4) and "loss/bc" in first
    runner.collect()
    runner.update()
    later = {k: float(v) for k, v in runner.update().items()}  # updates 8..11
    assert later["demos/fraction"] == 0.0 and later["demos/bc_coef"] == 0.0 and "loss/bc" not in later


# --- the behaviour-cloning term and TD-MPC2's pre-training ---


def _bc_error(act, demos: Demonstrations) -> float:
    obs = demos.obs.view(-1)
    return float((act(obs) - demos.action.view(-1, 2)).square().mean())


def test_the_bc_term_pulls_the_sac_actor_to_the_demonstrations(tmp_path):
    path = point_mass_demos(8, 800).save(tmp_path / "demos.npz")
    demos = Demonstrations.load(path)

    def trained(bc_coef: float) -> float:
        cfg = SacCfg(**SAC_SMALL, policy_frequency=1, actor_lr=1e-3, demos={"source": str(path), "bc_coef": bc_coef,
                                                             "bc_updates": 10_000})  # fmt: skip
        runner = SacRunner(PointMassEnv(8, seed=0, max_episode_length=20), cfg, logger_backend="none")
        runner.learn(30)  # 120 critic and actor updates
        return _bc_error(lambda o: runner.act(o, deterministic=True), demos)

    with_bc, without = trained(10.0), trained(0.0)
    assert with_bc < 0.06 and with_bc < without / 4  # measured 0.041 and 0.30


def test_tdmpc2_pretrains_on_demonstrations_before_its_first_env_step(tmp_path):
    path = point_mass_demos(8, 800).save(tmp_path / "demos.npz")
    demos = Demonstrations.load(path)
    env = PointMassEnv(4, seed=0, max_episode_length=20)
    cfg = TdMpc2Cfg(**TDMPC2_SMALL, demos={"source": str(path), "pretrain_updates": 150, "bc_coef": 5.0})
    runner = TdMpc2Runner(env, cfg, logger_backend="none")
    untrained = _bc_error(lambda o: runner.act(o), demos)
    updates_at_first_step = []
    calls = {"n": 0}
    agent_update, env_step = runner.agent.update, env.step

    def counting_update(*a, **k):
        calls["n"] += 1
        return agent_update(*a, **k)

    def recording_step(action):
        updates_at_first_step.append(calls["n"])
        return env_step(action)

    runner.agent.update, env.step = counting_update, recording_step
    runner.collect()
    assert updates_at_first_step[0] == 150 and runner.num_updates == 0, "pre-training is not on the schedules' clock"
    assert _bc_error(lambda o: runner.act(o), demos) < min(0.05, untrained / 3)
    runner.update()
    assert runner.num_updates == 2 and runner.buffer.steps_per_env == 800 // 4 + 1
