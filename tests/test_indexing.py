"""The step's gathers as views / ``index_select`` (``locomimic.utils.indexing``) equal the advanced indexing they
replace, bitwise: on random tensors and on a tracking env's state, command and motion library."""

from __future__ import annotations

import pytest
import torch

import locomimic
from locomimic.scene.scene import _as_slice
from locomimic.utils.indexing import as_index, take
from tracking_cfg import quiet_tracking_cfg


def test_consecutive_ids_become_slices():
    assert as_index([3, 4, 5], "cpu") == slice(3, 6)
    assert torch.equal(as_index([1, 2, 7], "cpu"), torch.tensor([1, 2, 7]))
    assert _as_slice([0, 1, 2]) == slice(0, 3)
    assert _as_slice([1, 2, 7]) == [1, 2, 7]


@pytest.mark.parametrize("shape", [(64, 31, 3), (64, 31, 4), (64, 31, 6), (16, 61, 4), (64, 36)])
def test_take_equals_advanced_indexing(shape):
    g = torch.Generator().manual_seed(0)
    x = torch.randn(*shape, generator=g)
    view = x[:, 1:]  # non-contiguous, as EntityData's views of the simulator buffers
    ids = torch.randint(shape[1] - 1, (14,), generator=g)
    assert torch.equal(take(view, ids), view[:, ids])
    assert torch.equal(take(view, slice(2, 9)), view[:, 2:9])
    frames = torch.randint(shape[0], (50,), generator=g)
    assert torch.equal(take(x, frames, dim=0), x[frames])
    if len(shape) == 3:
        assert torch.equal(take(view, ids)[..., :3], view[:, ids, :3])
        axes = torch.tensor([2, 0, 1])
        assert torch.equal(take(view, axes, dim=2), view[:, :, axes])


@pytest.fixture(scope="module")
def env():
    env = locomimic.make("Tracking-Flat-G1", num_envs=4, cfg=quiet_tracking_cfg(pushes=False))
    env.reset()
    action = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(3):
        env.step(action.normal_(0.0, 0.5))
    return env


def test_entity_data_equals_advanced_indexing(env):
    data, d = env.scene["robot"].data, env.sim.data
    ids = torch.tensor(data.entity.body_ids)
    assert torch.equal(data.body_pos_w, d.xpos[:, ids])
    assert torch.equal(data.body_quat_w, d.xquat[:, ids])
    assert torch.equal(data.body_ang_vel_w, d.cvel[:, ids, :3])
    sites = torch.tensor(data.entity.site_ids)
    assert torch.equal(data.site_pos_w, d.site_xpos[:, sites])
    assert torch.equal(data.joint_pos, d.qpos[:, torch.tensor(data.entity.joint_qpos_adr)])
    assert torch.equal(data.joint_vel, d.qvel[:, torch.tensor(data.entity.joint_dof_adr)])


def test_motion_command_equals_advanced_indexing(env):
    cmd = env.command_manager.get_term("motion")
    robot = cmd.robot.data
    assert torch.equal(cmd.body_pos_w, cmd.ref.body_pos_w[:, cmd._motion_body_ids])
    assert torch.equal(cmd.body_quat_w, cmd.ref.body_quat_w[:, cmd._motion_body_ids])
    assert torch.equal(cmd.robot_body_lin_vel_w, robot.body_lin_vel_w[:, cmd._robot_body_ids])
    assert torch.equal(cmd.robot_body_quat_w, robot.body_quat_w[:, cmd._robot_body_ids])
    lib = cmd.motion
    clips = torch.zeros(4, dtype=torch.long)
    frames = torch.tensor([0, 3, 100, 10**6])
    alpha = torch.tensor([0.0, 0.25, 0.5, 0.9])
    state = lib.state_at_frame(clips, frames, alpha)
    last = lib.num_frames[clips] - 1
    i0 = torch.minimum(frames.clamp_min(0), last)
    a, b = lib.frame_offsets[clips] + i0, lib.frame_offsets[clips] + torch.minimum(i0 + 1, last)
    assert torch.equal(state.body_pos_w, torch.lerp(lib.body_pos_w[a], lib.body_pos_w[b], alpha[:, None, None]))
    assert torch.equal(state.joint_pos, torch.lerp(lib.joint_pos[a], lib.joint_pos[b], alpha[:, None]))
    assert torch.equal(lib.state_at_frame(clips, frames).body_quat_w, lib.body_quat_w[a])


def test_joint_terms_on_a_slice_equal_the_list():
    x = torch.randn(64, 29)  # the joint terms reduce the selected joints: same sums on a view as on a gather
    for ids in ([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11], [12, 13, 14], list(range(15, 29))):
        assert torch.equal(x[:, _as_slice(ids)].square().sum(-1), x[:, ids].square().sum(-1))
        assert torch.equal(x[:, _as_slice(ids)].abs().sum(-1), x[:, ids].abs().sum(-1))
