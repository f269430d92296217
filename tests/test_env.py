"""The env contract and the rsl-rl VecEnv adapter."""

from __future__ import annotations

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

import locomimic
from locomimic.envs import RslRlVecEnv
from locomimic.rl import Collector


def test_env_contract_shapes_and_types():
    env = locomimic.make("Cartpole", num_envs=4)
    obs, extras = env.reset()
    assert isinstance(obs, TensorDict) and obs.batch_size == torch.Size([4])
    assert obs["policy"].shape == (4, env.observation_dims["policy"])
    obs, reward, terminated, truncated, extras = env.step(torch.zeros(4, env.num_actions))
    assert reward.shape == (4,) and reward.dtype == torch.float32
    assert terminated.dtype == torch.bool and truncated.dtype == torch.bool
    assert "log" in extras and "time_outs" in extras
    assert env.max_episode_length == round(env.cfg.episode_length_s / env.step_dt)


def test_vecenv_adapter_satisfies_rsl_rl():
    env = locomimic.make("Cartpole", num_envs=4)
    vec = RslRlVecEnv(env)
    assert isinstance(vec, VecEnv)
    assert vec.num_actions == 1 and vec.num_envs == 4
    obs = vec.get_observations()
    assert "policy" in obs.keys()
    obs, rew, dones, extras = vec.step(torch.zeros(4, 1))
    assert dones.shape == (4,) and extras["time_outs"].shape == (4,)
    vec.episode_length_buf = torch.full((4,), 7)
    assert (env.episode_length_buf == 7).all()


def test_collector_returns_true_final_observation():
    env = locomimic.make("Cartpole", num_envs=8, episode_length_s=0.1)
    collector = Collector(env, actor=lambda obs: torch.zeros(8, 1))
    for _ in range(env.max_episode_length - 1):
        t = collector.step()
        torch.testing.assert_close(t.next_obs["policy"], collector.obs["policy"])
    t = collector.step()  # every world times out here and auto-resets
    assert t.truncated.all()
    # the final observation is the pre-reset state, not the freshly reset one
    assert not torch.allclose(t.next_obs["policy"], collector.obs["policy"])
    stats = collector.stats.pop()
    assert stats["episode/count"] == 8 and stats["episode/length"] == env.max_episode_length
