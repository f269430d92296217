"""The velocity command: samples in its ranges, resamples on its interval, the standing share holds, the heading
steering turns towards its target, the metrics read the tracking error."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from locomimic.utils import math as lm
import torch

from locomimic.mdp.velocity_command import UniformVelocityCommand, UniformVelocityCommandCfg, VelocityRangesCfg

N = 4000


def _env(n=N, yaw=0.0):
    q = torch.tensor([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]).expand(n, 4)
    data = SimpleNamespace(root_quat_w=q, root_lin_vel_w=torch.zeros(n, 3), root_ang_vel_w=torch.zeros(n, 3))
    return SimpleNamespace(num_envs=n, device=torch.device("cpu"), scene={"robot": SimpleNamespace(data=data)})


def _command(env, **kw) -> UniformVelocityCommand:
    cfg = UniformVelocityCommandCfg(
        ranges=VelocityRangesCfg(lin_vel_x=(0.5, 1.0), lin_vel_y=(-0.3, -0.1), ang_vel_z=(0.2, 0.4)), **kw
    )
    cmd = cfg.class_type(cfg, env)
    cmd.reset(torch.ones(env.num_envs, dtype=torch.bool), torch.zeros(env.num_envs, dtype=torch.bool))
    return cmd


def test_samples_lie_in_their_ranges_and_the_standing_share_holds():
    torch.manual_seed(0)
    cmd = _command(_env(), rel_standing_envs=0.25)
    c = cmd.command
    standing = (c == 0).all(-1)
    assert torch.equal(standing, cmd.is_standing_env)
    assert standing.float().mean().item() == pytest.approx(0.25, abs=0.03)
    moving = c[~standing]
    assert moving[:, 0].min() >= 0.5 and moving[:, 0].max() <= 1.0
    assert moving[:, 1].min() >= -0.3 and moving[:, 1].max() <= -0.1
    assert moving[:, 2].min() >= 0.2 and moving[:, 2].max() <= 0.4


def test_commands_resample_on_their_interval_only():
    torch.manual_seed(1)
    cmd = _command(_env(n=8), resampling_time_range=(1.0, 1.0), rel_standing_envs=0.0)
    first = cmd.command.clone()
    for _ in range(9):  # 0.9 s: not yet due
        cmd.compute(0.1)
    assert torch.equal(cmd.command, first)
    cmd.compute(0.1001)
    assert (cmd.command != first).all()
    # a masked reset resamples only its worlds
    second = cmd.command.clone()
    mask = torch.tensor([True, False] * 4)
    cmd.reset(mask, torch.zeros(8, dtype=torch.bool))
    assert (cmd.command[mask] != second[mask]).all() and torch.equal(cmd.command[~mask], second[~mask])


def test_heading_command_steers_the_yaw_rate_towards_the_target():
    torch.manual_seed(2)
    env = _env(n=64, yaw=0.3)
    assert lm.yaw_from_quat(env.scene["robot"].data.root_quat_w)[0].item() == pytest.approx(0.3)
    cmd = _command(env, heading_command=True, rel_standing_envs=0.0, heading_control_stiffness=0.5)
    cmd.cfg.ranges.ang_vel_z = (-10.0, 10.0)  # no clip
    cmd.compute(0.02)
    expected = 0.5 * torch.remainder(cmd.heading_target - 0.3 + math.pi, 2 * math.pi) - 0.5 * math.pi
    torch.testing.assert_close(cmd.command[:, 2], expected)


def test_metrics_are_the_tracking_errors_in_the_yaw_frame():
    env = _env(n=2, yaw=math.pi / 2)
    cmd = _command(env, rel_standing_envs=0.0)
    cmd.vel_command_b.copy_(torch.tensor([[1.0, 0.0, 0.5], [1.0, 0.0, 0.5]]))
    data = env.scene["robot"].data
    data.root_lin_vel_w = torch.tensor([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # facing +y: world +y is forward
    data.root_ang_vel_w = torch.tensor([[0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    cmd.update_metrics(torch.zeros(2, dtype=torch.bool))
    torch.testing.assert_close(cmd.metrics["error_vel_xy"], torch.tensor([0.0, math.sqrt(2.0)]), atol=1e-6, rtol=0)
    torch.testing.assert_close(cmd.metrics["error_vel_yaw"], torch.tensor([0.0, 0.5]))
