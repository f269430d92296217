"""The recorded env step: state is updated in place (checked on CPU), replays equal eager steps (GPU)."""

from __future__ import annotations

import pytest
import torch

import locomimic
from locomimic.envs.step_graph import StepGraph, pack_log, rebound_tensors, unpack_log
from locomimic.managers.manager_term_config import RewardTermCfg

TASKS = ["Cartpole", "PassiveWalker", "Tracking-Flat-G1"]


def _actions(env, steps: int, seed: int = 0) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [0.3 * torch.randn(env.num_envs, env.num_actions, generator=g) for _ in range(steps)]


@pytest.mark.parametrize("task", TASKS)
def test_shipped_tasks_keep_their_state_tensors_in_place(task, single_thread):
    """A replayed graph reads and writes the tensors of the recording: a term that rebinds one breaks it."""
    env = locomimic.make(task, num_envs=4, device="cpu")
    env.record_final_obs = True  # the off-policy runners' path (a second observation pass per step)
    env.reset()
    actions = _actions(env, 6)
    env.step(actions[0])  # lazily made buffers exist after one step
    before = env.state_pointers()
    env.episode_length_buf.fill_(env.max_episode_length - 1)  # every world times out: the reset path runs
    for a in actions[1:]:
        env.step(a)
    after = env.state_pointers()
    assert len(before) > 20, "the walk found too few state tensors to mean anything"
    assert rebound_tensors(before, after) == []


def test_a_rebinding_term_is_named(single_thread):
    class Counter:
        def __init__(self, cfg, env):
            self.count = torch.zeros(env.num_envs)

        def __call__(self, env):
            self.count = self.count + 1  # rebinds: a replay would keep adding 1 to the recorded input
            return self.count

    cfg = locomimic.get_task("Cartpole").env_cfg()
    cfg.scene.num_envs = 2
    cfg.rewards["counter"] = RewardTermCfg(func=Counter, weight=1.0)
    env = locomimic.make("Cartpole", cfg=cfg)
    env.reset()
    env.step(torch.zeros(2, 1))
    before = env.state_pointers()
    env.step(torch.zeros(2, 1))
    assert rebound_tensors(before, env.state_pointers()) == ["env.reward_manager._terms['counter'].count"]


def test_log_scalars_travel_as_one_buffer():
    log = {"a": torch.tensor(1.5), "b": torch.tensor([2.0, 3.0]), "c": torch.tensor(4, dtype=torch.long)}
    layout, buffer = pack_log(log, "cpu")
    assert buffer.shape == (4,) and buffer.dtype == torch.float32
    out = unpack_log(layout, buffer.clone())
    assert list(out) == ["a", "b", "c"] and out["a"].shape == () and out["b"].shape == (2,)
    assert float(out["a"]) == 1.5 and out["b"].tolist() == [2.0, 3.0] and float(out["c"]) == 4.0
    assert unpack_log(*pack_log({}, "cpu")) == {}


def test_cpu_env_never_records(single_thread):
    env = locomimic.make("Cartpole", num_envs=2, device="cpu")
    env.reset()
    for _ in range(3):
        env.step(torch.zeros(2, 1))
    assert env._step_graphs == {}


@pytest.mark.gpu
@pytest.mark.parametrize("task", TASKS)
def test_replayed_step_equals_eager_step(task, gpu_device):
    """Same seed, same actions, no resets inside the window (random draws then cannot differ)."""
    runs = {}
    for capture in (True, False):
        env = locomimic.make(task, num_envs=64, device=gpu_device, capture_step=capture, seed=3)
        env.eval_mode()
        env.reset(seed=3)
        rows = []
        for a in _actions(env, 20):
            obs, reward, terminated, truncated, extras = env.step(a.to(gpu_device))
            rows.append((obs["policy"].clone(), reward.clone(), terminated | truncated))
        runs[capture] = (rows, env)
    env = runs[True][1]
    assert any(isinstance(g, StepGraph) for g in env._step_graphs.values()), "the step was not recorded"
    for (o1, r1, d1), (o2, r2, d2) in zip(runs[True][0], runs[False][0]):
        torch.testing.assert_close(o1, o2, atol=1e-4, rtol=1e-4)
        torch.testing.assert_close(r1, r2, atol=1e-4, rtol=1e-4)
        assert torch.equal(d1, d2)


@pytest.mark.gpu
def test_replayed_steps_reset_and_log(gpu_device):
    env = locomimic.make("Tracking-Flat-G1", num_envs=256, device=gpu_device, capture_step=True)
    env.reset()
    seen_done, logs = 0, []
    for i, a in enumerate(_actions(env, 120)):
        obs, reward, terminated, truncated, extras = env.step(a.to(gpu_device))
        seen_done += int((terminated | truncated).sum())
        logs.append(extras["log"])
    assert any(isinstance(g, StepGraph) for g in env._step_graphs.values())
    assert seen_done > 0 and torch.isfinite(obs["policy"]).all() and torch.isfinite(reward).all()
    assert int(env.episode_length_buf.max()) <= 120
    # log values are copies: two steps' logs are different tensors
    key = next(k for k in logs[-1] if k.startswith("Episode_Termination/"))
    assert logs[-1][key].data_ptr() != logs[-2][key].data_ptr()
