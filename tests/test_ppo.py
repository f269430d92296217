"""PPO through rsl-rl on the example task: checkpoints, ONNX export, and learning on CPU."""

from __future__ import annotations

import copy

import numpy as np
import onnxruntime as ort
import pytest
import torch
from omegaconf import OmegaConf

import locomimic
from locomimic.agents.ppo import PpoRunner, ppo_config
from locomimic.export.onnx import read_metadata
from locomimic.tasks.cartpole.cartpole_env_cfg import cartpole_ppo_cfg


def ppo_cfg(**over) -> dict:
    cfg = OmegaConf.to_container(OmegaConf.merge(ppo_config(), cartpole_ppo_cfg(), over))
    return copy.deepcopy(cfg)


def test_checkpoint_round_trip_gives_same_actions(tmp_path):
    torch.manual_seed(0)
    env = locomimic.make("Cartpole", num_envs=8)
    runner = PpoRunner(env, ppo_cfg(num_steps_per_env=8), log_dir=tmp_path)
    runner.learn(2)
    obs = env.obs
    expected = runner.act(obs)
    runner.save(tmp_path / "ckpt.pt")
    other = PpoRunner(locomimic.make("Cartpole", num_envs=8), ppo_cfg(num_steps_per_env=8), log_dir=None)
    other.load(tmp_path / "ckpt.pt")
    assert other.current_iteration == 2
    torch.testing.assert_close(other.act(obs), expected)
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_onnx_export_matches_torch_and_carries_metadata(tmp_path):
    env = locomimic.make("Cartpole", num_envs=8)
    runner = PpoRunner(env, ppo_cfg(num_steps_per_env=8), log_dir=None)
    runner.learn(1)  # normalizer statistics are non-trivial now
    path = tmp_path / "policy.onnx"
    assert runner.export_onnx(path) < 1e-5
    obs = env.obs["policy"].numpy()
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(["actions"], {"obs": obs})[0]
    np.testing.assert_allclose(got, runner.act(env.obs).numpy(), atol=1e-5)
    meta = read_metadata(path)
    assert meta["joint_names"] == "slider"
    assert float(meta["joint_stiffness"]) == pytest.approx(60.0)
    assert meta["observation_names"] == "joint_pos,joint_vel"


def _mean_return(env, act, episodes_steps: int = 250) -> float:
    env.eval_mode()
    obs, _ = env.reset(seed=123)
    total = torch.zeros(env.num_envs)
    alive = torch.ones(env.num_envs, dtype=torch.bool)
    for _ in range(episodes_steps):
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total += reward * alive
        alive &= ~(terminated | truncated)
    return float(total.mean())


def test_ppo_learns_cartpole_within_two_minutes():
    torch.manual_seed(0)
    env = locomimic.make("Cartpole", num_envs=64)
    random_return = _mean_return(env, lambda obs: torch.randn(64, 1) * 0.5)
    env = locomimic.make("Cartpole", num_envs=64)
    runner = PpoRunner(env, ppo_cfg(), log_dir=None)
    runner.learn(40)
    trained = _mean_return(locomimic.make("Cartpole", num_envs=64), lambda obs: runner.act(obs))
    print(f"cartpole return: random {random_return:.2f}, PPO {trained:.2f}")
    assert trained > random_return + 3.0
