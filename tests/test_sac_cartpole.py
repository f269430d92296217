"""SAC and MeanSAC learn the example task (Cartpole, through the real env) on CPU."""

from __future__ import annotations

import pytest
import torch

import locomimic
from locomimic.agents.sac import SacCfg, SacRunner, mean_sac_cfg


pytestmark = pytest.mark.usefixtures("single_thread")


def mean_return(act, num_envs: int = 32, steps: int = 250) -> float:
    env = locomimic.make("Cartpole", num_envs=num_envs).eval_mode()
    obs, _ = env.reset(seed=123)
    total = torch.zeros(num_envs)
    alive = torch.ones(num_envs, dtype=torch.bool)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total += reward * alive
        alive &= ~(terminated | truncated)
    return float(total.mean())


SMALL = dict(actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64], batch_size=256, num_updates_per_iteration=4,
             learning_starts=5, log_interval=500, buffer_capacity_per_env=1000)


@pytest.mark.parametrize("variant", ["sac", "meansac"])
def test_learns_cartpole_clearly_above_random(variant):
    torch.manual_seed(0)
    random_return = mean_return(lambda obs: torch.rand(obs.batch_size[0], 1) * 2 - 1)
    cfg = SacCfg(**SMALL) if variant == "sac" else mean_sac_cfg(**SMALL)
    runner = SacRunner(locomimic.make("Cartpole", num_envs=32), cfg, log_dir=None, device="cpu", logger_backend="none")
    runner.learn(2000)
    trained = mean_return(lambda obs: runner.act(obs))
    print(f"{variant}: random {random_return:.2f} -> trained {trained:.2f}")
    assert trained > random_return + 2.0
