"""Manager semantics on a tiny cart-pole scene (CPU, 4-8 worlds)."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnv
from locomimic.managers import (
    EventTermCfg,
    GaussianNoiseCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from locomimic.tasks.cartpole.cartpole_env_cfg import CartpoleEnvCfg


def constant(env, value: float) -> torch.Tensor:
    return torch.full((env.num_envs,), value, device=env.device)


def step_counter(env) -> torch.Tensor:
    return env.episode_length_buf.float().unsqueeze(-1)


def fail_at(env, steps: int) -> torch.Tensor:
    return env.episode_length_buf >= steps


def make_env(num_envs=4, **changes) -> ManagerBasedRlEnv:
    cfg = CartpoleEnvCfg()
    cfg.scene.num_envs = num_envs
    cfg = dataclasses.replace(cfg, **changes)
    return ManagerBasedRlEnv(cfg, device="cpu")


def test_reward_weights_and_dt_scaling():
    env = make_env(
        rewards={
            "a": RewardTermCfg(func=constant, params={"value": 1.0}, weight=2.0),
            "b": RewardTermCfg(func=constant, params={"value": 3.0}, weight=-0.5),
            "off": RewardTermCfg(func=constant, params={"value": 100.0}, weight=0.0),
            "removed": None,
        }
    )
    env.reset()
    _, reward, *_ = env.step(torch.zeros(4, 1))
    expected = (2.0 * 1.0 - 0.5 * 3.0) * env.step_dt
    torch.testing.assert_close(reward, torch.full((4,), expected))
    assert env.reward_manager.term_names == ["a", "b"]  # zero weight and None are not evaluated
    torch.testing.assert_close(env.reward_manager.episode_sums["a"], torch.full((4,), 2.0 * env.step_dt))


def test_episode_reward_sums_are_logged_on_reset():
    env = make_env(
        rewards={"a": RewardTermCfg(func=constant, params={"value": 1.0}, weight=1.0)},
        terminations={"fail": TerminationTermCfg(func=fail_at, params={"steps": 3})},
    )
    env.reset()
    for _ in range(3):
        _, _, terminated, _, extras = env.step(torch.zeros(4, 1))
    assert terminated.all()
    # 3 steps of 1.0 * dt, normalised per episode second
    logged = float(extras["log"]["Episode_Reward/a"])
    assert logged == pytest.approx(3 * env.step_dt / env.max_episode_length_s, rel=1e-5)
    assert float(env.reward_manager.episode_sums["a"].abs().sum()) == 0.0


def test_time_out_is_truncation_not_termination():
    env = make_env(episode_length_s=0.1, terminations={"time_out": TerminationTermCfg(func=mdp.time_out, time_out=True)})
    env.reset()
    n = env.max_episode_length
    for i in range(n):
        _, _, terminated, truncated, extras = env.step(torch.zeros(4, 1))
        if i < n - 1:
            assert not truncated.any()
    assert truncated.all() and not terminated.any()
    assert torch.equal(extras["time_outs"], truncated)
    assert (env.episode_length_buf == 0).all()  # auto-reset


def test_failure_wins_over_time_out():
    env = make_env(
        episode_length_s=0.04,
        terminations={
            "time_out": TerminationTermCfg(func=mdp.time_out, time_out=True),
            "fail": TerminationTermCfg(func=fail_at, params={"steps": 2}),
        },
    )
    env.reset()
    for _ in range(env.max_episode_length):
        _, _, terminated, truncated, _ = env.step(torch.zeros(4, 1))
    assert terminated.all() and not truncated.any()


def _noisy_obs_env():
    return make_env(
        observations={
            "policy": ObservationGroupCfg(
                terms={"q": ObservationTermCfg(func=mdp.joint_pos_rel, noise=GaussianNoiseCfg(std=1.0))},
                enable_corruption=True,
            )
        }
    )


def test_noise_on_in_training_off_in_eval():
    env = _noisy_obs_env()
    obs, _ = env.reset()
    clean = mdp.joint_pos_rel(env)
    assert (obs["policy"] - clean).abs().max() > 0.1
    env.eval_mode()
    obs, _ = env.reset()
    torch.testing.assert_close(obs["policy"], mdp.joint_pos_rel(env))


def test_history_stacking_oldest_first_and_reset_fill():
    env = make_env(
        observations={
            "policy": ObservationGroupCfg(terms={"t": ObservationTermCfg(func=step_counter, history_length=3)})
        },
        terminations={"fail": TerminationTermCfg(func=fail_at, params={"steps": 5})},
    )
    obs, _ = env.reset()
    assert env.observation_dims == {"policy": 3}
    torch.testing.assert_close(obs["policy"][0], torch.tensor([0.0, 0.0, 0.0]))  # filled with the first frame
    for _ in range(4):
        obs, *_ = env.step(torch.zeros(4, 1))
    torch.testing.assert_close(obs["policy"][0], torch.tensor([2.0, 3.0, 4.0]))
    obs, *_ = env.step(torch.zeros(4, 1))  # step 5 fails -> reset -> history restarts at 0
    torch.testing.assert_close(obs["policy"][0], torch.tensor([0.0, 0.0, 0.0]))


def test_observation_clip_and_scale():
    env = make_env(
        observations={
            "policy": ObservationGroupCfg(
                terms={
                    "a": ObservationTermCfg(func=lambda env: torch.full((env.num_envs, 2), 5.0), clip=(-1.0, 1.0)),
                    "b": ObservationTermCfg(func=lambda env: torch.ones(env.num_envs, 1), scale=0.5),
                }
            )
        }
    )
    obs, _ = env.reset()
    torch.testing.assert_close(obs["policy"], torch.tensor([[1.0, 1.0, 0.5]]).expand(4, 3))


def test_reset_events_touch_only_reset_worlds():
    def fail_env0(env):
        out = torch.zeros(env.num_envs, dtype=torch.bool)
        out[0] = env.episode_length_buf[0] >= 2
        return out

    env = make_env(
        terminations={"fail0": TerminationTermCfg(func=fail_env0)},
        events={
            "kick": EventTermCfg(
                func=mdp.reset_joints_by_offset, mode="reset",
                params={"position_range": (0.2, 0.3), "velocity_range": (0.0, 0.0)},
            )
        },
    )
    env.reset()
    env.step(torch.zeros(4, 1))
    before = env.scene["robot"].data.joint_pos.clone()
    env.step(torch.zeros(4, 1))  # world 0 fails and is reset; the others keep integrating
    after_reset = env.sim.data.qpos.clone()
    q0 = env.scene["robot"].data.joint_pos[0]
    assert ((q0 >= 0.2 - 1e-6) & (q0 <= 0.3 + 1e-6)).all()  # world 0 got the reset offsets
    assert env.episode_length_buf[0] == 0 and (env.episode_length_buf[1:] == 2).all()
    # the other worlds were not re-sampled: their pole angle moved by physics only (continuously)
    assert ((after_reset[1:, 1] - before[1:, 1]).abs() < 0.05).all()


def test_unknown_term_param_fails_with_names():
    with pytest.raises(TypeError, match="unknown params"):
        make_env(rewards={"a": RewardTermCfg(func=constant, params={"valu": 1.0}, weight=1.0)})


def test_wrong_action_shape_fails():
    env = make_env()
    env.reset()
    with pytest.raises(ValueError, match="expected"):
        env.step(torch.zeros(4, 2))


def test_interval_events_fire_per_env():
    fired = []

    def record(env, env_mask):
        fired.append(env_mask.clone())

    env = make_env(events={"tick": EventTermCfg(func=record, mode="interval", interval_range_s=(0.05, 0.05))})
    env.reset()
    for _ in range(6):
        env.step(torch.zeros(4, 1))
    counts = torch.stack(fired).sum(0)
    # step dt 0.02 s: fires at ~0.06 s and ~0.12 s -> twice in 6 steps, in every world
    assert (counts == 2).all()
