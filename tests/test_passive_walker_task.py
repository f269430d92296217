"""The PassiveWalker task on MuJoCo Warp: actions by name, reward, terminations, resets, the expert in the env."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import locomimic
from locomimic.robots.passive_walker import ACTION_JOINT_NAMES, ACTION_LIMITS, INIT_FORWARD_SPEED, SLIDE_X, TORSO_PITCH
from locomimic.tasks.passive_walker.curriculum.demos import Demos, collect
from locomimic.tasks.passive_walker.curriculum.evaluation import evaluate
from locomimic.tasks.passive_walker.mdp import expert_action


pytestmark = pytest.mark.usefixtures("single_thread")


def make(num_envs: int = 2, **kw):
    return locomimic.make("PassiveWalker", num_envs=num_envs, **kw)


def test_registered_with_its_ppo_config():
    assert "PassiveWalker" in locomimic.list_tasks()
    spec = locomimic.registry.get_task("PassiveWalker")
    ppo = spec.agents["ppo"]()
    assert ppo["num_steps_per_env"] == 128 and ppo["obs_groups"]["actor"] == ["policy"]
    cfg = spec.env_cfg()
    assert cfg.sim.timestep == 0.001 and cfg.episode_length_s == 10.0


def test_actions_are_the_targets_of_the_named_joints_clipped():
    env = make()
    env.reset()
    action = torch.tensor([[0.3, -0.1, 0.2], [0.9, -0.7, 0.7]])  # second row beyond every limit
    env.action_manager.process(action)
    env.action_manager.apply()
    robot = env.scene["robot"]
    ctrl = env.sim.data.ctrl
    for j, name in enumerate(ACTION_JOINT_NAMES):
        ctrl_id = robot.actuator_ids[robot.actuator_names.index(name)]
        assert float(ctrl[0, ctrl_id]) == pytest.approx(float(action[0, j]))
        lim = ACTION_LIMITS[j]
        assert float(ctrl[1, ctrl_id]) == pytest.approx(float(np.clip(action[1, j], -lim, lim)))
    assert robot.actuator_names != list(ACTION_JOINT_NAMES)  # the actuator order differs: mapped by name


def test_reset_launches_the_walker_and_observation_hides_distance():
    env = make(3)
    env.cfg.events["reset_walker"].params.update(speed_range=(0.0, 0.0), hip_range=(0.0, 0.0), pitch_rate_range=(0.0, 0.0))
    obs, _ = env.reset()
    data = env.scene["robot"].data
    assert torch.allclose(data.joint_vel[:, SLIDE_X], torch.full((3,), INIT_FORWARD_SPEED))
    assert torch.allclose(data.joint_pos, torch.zeros_like(data.joint_pos))
    for _ in range(5):
        obs, *_ = env.step(expert_action(env))
    assert float(data.joint_pos[0, SLIDE_X]) > 0.0
    assert obs["policy"].shape == (3, 11) and torch.all(obs["policy"][:, 0] == 0.0)  # slide_x slot zeroed
    assert obs["policy"][0, 3] == pytest.approx(float(data.joint_vel[0, SLIDE_X]))  # forward speed kept


def test_reward_is_the_forward_progress_of_the_step_times_the_scale():
    env = make(2)
    env.cfg.rewards["progress"].weight = 2.0
    env.reset()
    data = env.scene["robot"].data
    for _ in range(3):
        before = data.joint_pos[:, SLIDE_X].clone()
        _, reward, terminated, truncated, _ = env.step(expert_action(env))
        assert not (terminated | truncated).any()
        torch.testing.assert_close(reward, 2.0 * (data.joint_pos[:, SLIDE_X] - before), atol=1e-6, rtol=1e-5)


def test_falls_terminate_and_the_time_limit_truncates():
    env = make(3, episode_length_s=0.05)
    env.reset()
    data = env.scene["robot"].data
    q = data.joint_pos.clone()
    q[0, TORSO_PITCH] = 0.9  # tilted past 0.8 rad
    q[1, 1] = -0.85  # slide_z: torso centre at 0.45 m, below 0.5 m
    data.write_joint_state(q)
    env.sim.forward()
    terminated, truncated = env.termination_manager.compute()
    assert terminated.tolist() == [True, True, False] and not truncated.any()
    env.reset()
    for _ in range(5):
        _, _, terminated, truncated, _ = env.step(expert_action(env))
    assert truncated.all() and not terminated.any()  # 5 steps x 10 ms = 0.05 s


def test_expert_targets_do_not_depend_on_how_often_observations_are_computed():
    """The final-observation pass (``record_final_obs``) evaluates the expert twice in a step."""
    runs = []
    for record in (False, True):
        env = make(2, episode_length_s=0.15)
        env.record_final_obs = record
        env.reset(seed=3)
        actions = []
        for _ in range(40):  # crosses two auto-resets
            actions.append(expert_action(env).clone())
            env.step(actions[-1])
        runs.append(torch.stack(actions))
    torch.testing.assert_close(runs[0], runs[1])
    assert set(np.round(runs[0][..., 0].flatten().tolist(), 6)) == {-0.5, 0.5}  # the hip switched legs


def test_demos_record_the_expert_targets_not_the_noisy_executed_ones(tmp_path):
    env = make(4)
    demos, log = collect(env, 40, action_noise=(0.15, 0.05, 0.05))
    assert len(demos) == 160 and demos.obs.shape == (160, 11) and demos.actions.shape == (160, 3)
    assert set(np.round(demos.actions[:, 0], 6)) == {-0.5, 0.5}
    assert set(np.round(demos.actions[:, 1:], 6).ravel()) <= {-0.25, 0.0}
    assert log["t"].shape == (40,) and not log["fell"]
    train, held = demos.split(0.25)
    assert not set(train.world) & set(held.world) and len(train) + len(held) == len(demos)
    loaded = Demos.load(demos.save(tmp_path / "demos.npz"))
    np.testing.assert_array_equal(loaded.actions, demos.actions)


def test_expert_walks_ten_seconds_in_every_batched_world():
    env = make(4)
    stats = evaluate(env, {"expert": lambda obs: obs["expert"]}, seed=0)["expert"]
    s = stats.summary()
    print(f"expert in the batched env: {s}")
    assert s["falls"] == 0 and s["episode_s"] == pytest.approx(10.0)
    assert s["progress_per_step"] > 0.015  # about 2 m/s at 100 Hz
