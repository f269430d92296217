"""BC-initialised PPO: the imitation schedule, BC initialisation, the joint loss, ride-along evaluation."""

from __future__ import annotations

import copy

import pytest
import torch

import locomimic
from locomimic.agents.ppo import PpoRunner
from locomimic.agents.ppo.imitation import ImitationPpoRunner, ImitationSchedule
from locomimic.tasks.passive_walker.curriculum.bc import BcPolicy
from locomimic.tasks.passive_walker.curriculum.evaluation import RideAlongEval
from locomimic.tasks.passive_walker.curriculum.finetune import PpoStageCfg, ppo_agent_cfg


pytestmark = pytest.mark.usefixtures("single_thread")


def agent_cfg(bc_seeded: bool = True, **imitation) -> dict:
    cfg = ppo_agent_cfg(PpoStageCfg(hidden_dims=(32, 32)), bc_seeded)
    cfg["num_steps_per_env"] = 8
    cfg["imitation"].update(imitation)
    return cfg


def make_env(num_envs: int = 4):
    return locomimic.make("PassiveWalker", num_envs=num_envs)


def test_linear_schedule_anneals_to_zero():
    s = ImitationSchedule(coef=2.0, anneal_iterations=4, schedule="linear")
    assert [s.beta(t) for t in range(6)] == pytest.approx([2.0, 1.5, 1.0, 0.5, 0.0, 0.0])


def test_exponential_schedule_decays_then_stops():
    s = ImitationSchedule(coef=1.0, anneal_iterations=10, schedule="exponential")
    betas = [s.beta(t) for t in range(12)]
    assert betas[0] == 1.0 and betas[10] == 0.0 and betas[11] == 0.0
    assert betas[5] == pytest.approx(torch.exp(torch.tensor(-2.5)).item())
    assert all(a > b for a, b in zip(betas[:10], betas[1:10]))
    with pytest.raises(ValueError, match="schedule"):
        ImitationSchedule(schedule="cosine")


def test_runner_applies_the_schedule_and_the_critic_warmup():
    env = make_env()
    runner = ImitationPpoRunner(env, agent_cfg(coef=1.0, anneal_iterations=2, critic_warmup_iterations=1))
    actor_before = copy.deepcopy(runner.alg.get_policy().mlp.state_dict())
    critic_before = copy.deepcopy(runner.alg.critic.state_dict())
    runner.learn(1)  # warm-up: the critic learns, the actor does not move
    for k, v in runner.alg.get_policy().mlp.state_dict().items():
        torch.testing.assert_close(v, actor_before[k])
    assert any(not torch.equal(v, critic_before[k]) for k, v in runner.alg.critic.state_dict().items())
    runner.learn(2)
    assert [t["beta"] for t in runner.timings] == [1.0, 0.5, 0.0]
    assert any(not torch.equal(v, actor_before[k]) for k, v in runner.alg.get_policy().mlp.state_dict().items())


def test_bc_initialised_actor_acts_like_the_bc_policy(tmp_path):
    env = make_env()
    torch.manual_seed(1)
    bc = BcPolicy(11, 3, (32, 32), "elu")
    bc.obs_normalizer.update(torch.randn(256, 11) * 3 + 1)
    bc.eval()
    path = bc.save(tmp_path / "bc.pt")
    runner = ImitationPpoRunner(env, agent_cfg(), bc_policy=BcPolicy.load(path).state_dict())  # a state dict
    obs = env.obs
    torch.testing.assert_close(runner.act(obs, deterministic=True), bc.act(obs))
    count = int(runner.alg.get_policy().obs_normalizer.count)
    runner.learn(1)  # the BC normaliser stays frozen
    assert int(runner.alg.get_policy().obs_normalizer.count) == count
    wrong = BcPolicy(11, 3, (16,), "elu")
    with pytest.raises(ValueError, match="does not match the actor"):
        runner.load_bc(wrong)  # a module


def test_without_imitation_the_update_is_rsl_rl_ppo():
    """Same storage, same seed: ImitationPpo with beta = 0 updates exactly like rsl-rl's PPO."""
    cfg = agent_cfg(bc_seeded=False)
    plain_cfg = {k: v for k, v in cfg.items() if k != "imitation"}
    torch.manual_seed(0)
    ours = ImitationPpoRunner(make_env(), cfg)
    torch.manual_seed(0)
    theirs = PpoRunner(make_env(), plain_cfg)
    theirs.alg.load(ours.alg.save(), None, strict=True)
    with torch.inference_mode():  # one rollout by ours, copied into theirs
        obs = ours.env.get_observations()
        for _ in range(cfg["num_steps_per_env"]):
            obs, rewards, dones, extras = ours.env.step(ours.alg.act(obs))
            ours.alg.process_env_step(obs, rewards, dones, extras)
        ours.alg.compute_returns(obs)
    theirs.alg.storage = copy.deepcopy(ours.alg.storage)
    torch.manual_seed(7)
    loss_ours = ours.alg.update()
    torch.manual_seed(7)
    loss_theirs = theirs.alg.update()
    for key in ("value", "surrogate", "entropy"):
        assert loss_ours[key] == pytest.approx(loss_theirs[key], rel=1e-5, abs=1e-7)
    for name in ("actor", "critic"):
        a, b = getattr(ours.alg, name).state_dict(), getattr(theirs.alg, name).state_dict()
        for k in a:
            torch.testing.assert_close(a[k], b[k], msg=f"{name}.{k}")
    assert ours.alg.learning_rate == theirs.alg.learning_rate


def test_imitation_loss_pulls_the_actor_toward_the_expert():
    """One update on the same rollout: with beta the actor moves toward the expert's labels, without it not."""
    after = {}
    for coef in (0.0, 1000.0):
        torch.manual_seed(0)
        cfg = agent_cfg(coef=coef, anneal_iterations=10, critic_warmup_iterations=0)
        cfg["algorithm"]["schedule"] = "fixed"
        runner = ImitationPpoRunner(make_env(8), cfg)
        start = copy.deepcopy(runner.alg.get_policy())
        runner.learn(1)
        batch = runner.alg.storage.observations.flatten(0, 1)  # the rollout the update used
        with torch.inference_mode():
            before = float((start(batch) - batch["expert"]).square().mean())
            after[coef] = float((runner.alg.get_policy()(batch) - batch["expert"]).square().mean())
    assert after[1000.0] < 0.9 * before and after[1000.0] < 0.9 * after[0.0], (before, after)


def test_ride_along_evaluation_runs_frozen_snapshots_on_extra_worlds():
    env = locomimic.make("PassiveWalker", num_envs=4 + 2 * 2, episode_length_s=0.2)
    evals = RideAlongEval(env, num_train=4, num_groups=2, worlds_per_group=2, interval=1)
    view = evals.train_view()
    runner = ImitationPpoRunner(view, agent_cfg())
    assert runner.env.num_envs == 4 and runner.alg.storage.num_envs == 4
    assert evals.maybe_start(0, runner.alg.get_policy())
    runner.learn(3)  # 24 steps: the 20-step evaluation completes
    results = evals.finish()
    assert [it for it, _ in results] == [0]
    stats = results[0][1]
    assert stats.steps.tolist() == [20, 20] or bool(stats.fell.any())
    assert stats.summary()["worlds"] == 2
    with pytest.raises(ValueError, match="num_train"):
        RideAlongEval(env, num_train=5, num_groups=2, worlds_per_group=2)
