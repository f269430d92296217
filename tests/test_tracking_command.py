"""The motion command: reset onto the reference, reset noise, the clock, the relative reference,
adaptive start sampling, motion files, and the play ghost."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

import locomimic
from locomimic.motions import MotionFormatError, convert_csv, load_npz, save_npz
from locomimic.motions.synth import default_walk_clip_path
from locomimic.tasks.tracking.mdp import MotionSampler
from locomimic.utils import math as lm
from tracking_cfg import quiet_tracking_cfg

LAFAN_CSV = "data/motions/lafan1_g1_dance1_subject2.csv"
CLIP_FIELDS = ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")


@pytest.fixture(scope="module")
def env():
    env = locomimic.make("Tracking-Flat-G1", num_envs=4, cfg=quiet_tracking_cfg(pushes=False))
    env.reset()
    return env


def test_reset_puts_the_robot_on_the_reference(env):
    env.reset()
    cmd = env.command_manager.get_term("motion")
    data = env.scene["robot"].data
    assert cmd.command.shape == (4, 58)
    torch.testing.assert_close(data.root_pos_w, cmd.root_pos_w, atol=1e-6, rtol=0)
    assert (lm.quat_error_magnitude(data.root_quat_w, cmd.root_quat_w) < 1e-4).all()
    torch.testing.assert_close(data.joint_pos, cmd.joint_pos, atol=1e-6, rtol=0)
    torch.testing.assert_close(data.joint_vel, cmd.joint_vel, atol=1e-6, rtol=0)
    # every tracked body follows (up to the clip's interpolation between frames)
    torch.testing.assert_close(cmd.robot_body_pos_w, cmd.body_pos_w, atol=2e-4, rtol=0)
    assert (lm.quat_error_magnitude(cmd.robot_body_quat_w, cmd.body_quat_w) < 1e-3).all()
    # on the reference the relative reference is the reference itself
    torch.testing.assert_close(cmd.body_pos_relative_w, cmd.body_pos_w, atol=1e-5, rtol=0)


def test_a_robot_set_from_the_clip_moves_at_the_clip_s_velocities():
    """The reference velocities are the kinematic chain's: a robot written from the clip's qpos / qvel (reset
    without noise, at frames mid-walk) has the clip's body velocities in the simulator, to float precision."""
    env = locomimic.make("Tracking-Flat-G1", num_envs=8, cfg=quiet_tracking_cfg(pushes=False, sampling_mode="uniform"))
    torch.manual_seed(0)
    env.reset()
    cmd = env.command_manager.get_term("motion")
    assert (cmd.motion_time > 1.0).sum() >= 4  # most worlds walk (the clip stands for its first second)
    assert cmd.body_lin_vel_w.abs().max() > 1.0 and cmd.body_ang_vel_w.abs().max() > 2.0
    torch.testing.assert_close(cmd.robot_body_lin_vel_w, cmd.body_lin_vel_w, atol=1e-5, rtol=0)
    torch.testing.assert_close(cmd.robot_body_ang_vel_w, cmd.body_ang_vel_w, atol=1e-5, rtol=0)


def test_reset_noise_stays_in_its_ranges():
    env = locomimic.make("Tracking-Flat-G1", num_envs=8, cfg=quiet_tracking_cfg(reset_noise=True, encoder_bias=True))
    env.reset()
    cmd = env.command_manager.get_term("motion")
    data = env.scene["robot"].data
    dpos = (data.root_pos_w - cmd.root_pos_w).abs()
    assert (dpos <= torch.tensor([0.05, 0.05, 0.01]) + 1e-6).all() and (dpos[:, 0] > 0).all()
    tilt = lm.quat_error_magnitude(data.root_quat_w, cmd.root_quat_w)
    assert (tilt > 0).all() and (tilt <= (0.1**2 + 0.1**2 + 0.2**2) ** 0.5 + 1e-5).all()
    dq = (data.joint_pos - cmd.joint_pos).abs()
    limits = data.soft_joint_pos_limits
    assert (dq <= 0.1 + 1e-6).all() and dq.max() > 0.05
    assert ((data.joint_pos >= limits[..., 0] - 1e-6) & (data.joint_pos <= limits[..., 1] + 1e-6)).all()
    dv = (data.root_lin_vel_w - cmd.ref.body_lin_vel_w[:, 0]).abs()
    assert (dv <= torch.tensor([0.5, 0.5, 0.2]) + 1e-5).all() and dv.max() > 0.1


def test_clock_advances_and_restarts_at_the_clip_end():
    env = locomimic.make("Tracking-Flat-G1", num_envs=2, cfg=quiet_tracking_cfg(pushes=False, sampling_mode="start"))
    env.reset()
    cmd = env.command_manager.get_term("motion")
    assert (cmd.motion_time == 0).all()
    env.step(torch.zeros(2, 29))
    torch.testing.assert_close(cmd.motion_time, torch.full((2,), env.step_dt, dtype=torch.float64))
    cmd.set_motion_time(cmd.motion.durations[cmd.clip_ids], torch.tensor([False, True]))  # world 1: last frame
    env.step(torch.zeros(2, 29))
    torch.testing.assert_close(cmd.motion_time, torch.tensor([2 * env.step_dt, 0.0], dtype=torch.float64))
    # the restarted world was put back on the reference at its new start, kinematics included
    data = env.scene["robot"].data
    torch.testing.assert_close(data.root_pos_w[1], cmd.root_pos_w[1], atol=1e-6, rtol=0)
    torch.testing.assert_close(cmd.robot_body_pos_w[1], cmd.body_pos_w[1], atol=2e-4, rtol=0)


def test_holding_the_last_frame_instead():
    env = locomimic.make("Tracking-Flat-G1", num_envs=1, cfg=quiet_tracking_cfg(pushes=False, sampling_mode="start", restart_at_motion_end=False))
    env.reset()
    cmd = env.command_manager.get_term("motion")
    cmd.set_motion_time(cmd.motion.durations[:1] - 0.001)
    env.step(torch.zeros(1, 29))
    assert float(cmd.motion_time[0]) == pytest.approx(float(cmd.motion.durations[0]))
    last = cmd.motion.state_at_frame(cmd.clip_ids, cmd.motion.num_frames[:1] - 1)
    torch.testing.assert_close(cmd.joint_pos, last.joint_pos)


def test_the_clock_is_exact_after_1e5_steps(tmp_path):
    """10^5 env steps (2000 s): the motion time is steps x dt and the reference is the stored frame
    itself (a float32 ``t += dt`` clock is 1.3 s ahead by then)."""
    walk = load_npz(default_walk_clip_path())

    def slow(fps: float, num_frames: int):  # the walk's frames played slowly: 2000 s fit in a few thousand
        arrays = {f: getattr(walk, f) for f in CLIP_FIELDS}
        return dataclasses.replace(walk, fps=fps, **{f: np.resize(a, (num_frames, *a.shape[1:])) for f, a in arrays.items()})

    cfg = quiet_tracking_cfg(pushes=False, sampling_mode="start", restart_at_motion_end=False)
    # 0.03 and 0.05 frames a step: neither is a binary fraction
    cfg.motion_file = [str(save_npz(slow(1.5, 3101), tmp_path / "a.npz")),
                       str(save_npz(slow(2.5, 5101), tmp_path / "b.npz"))]
    env = locomimic.make("Tracking-Flat-G1", num_envs=2, cfg=cfg)
    cmd = env.command_manager.get_term("motion")
    cmd.clip_ids.copy_(torch.tensor([0, 1]))
    cmd.set_motion_time(torch.zeros(2))
    cmd.steps.fill_(10**5 - 1)  # what 10^5 - 1 steps leave; the last one runs
    cmd.compute(env.step_dt)
    assert (cmd.steps == 10**5).all()
    expected = torch.full((2,), 10**5 * env.step_dt, dtype=torch.float64)
    torch.testing.assert_close(cmd.motion_time, expected, atol=0, rtol=1e-15)
    frames = cmd.motion.state_at_frame(cmd.clip_ids, torch.tensor([3000, 5000]))
    torch.testing.assert_close(cmd.ref.body_pos_w, frames.body_pos_w, atol=0, rtol=0)
    torch.testing.assert_close(cmd.ref.joint_pos, frames.joint_pos, atol=0, rtol=0)
    # one step on: 0.03 and 0.05 of the way to the next frame
    cmd.compute(env.step_dt)
    after = cmd.motion.state_at_frame(cmd.clip_ids, torch.tensor([3001, 5001]))
    alpha = torch.tensor([[0.03], [0.05]])
    torch.testing.assert_close(cmd.ref.joint_pos, torch.lerp(frames.joint_pos, after.joint_pos, alpha))


def test_relative_reference_follows_the_robot_heading_and_position(env):
    env.reset()
    cmd = env.command_manager.get_term("motion")
    data = env.scene["robot"].data
    turn = lm.quat_from_angle_axis(torch.full((4,), 1.2), torch.tensor([[0.0, 0.0, 1.0]]).expand(4, 3))
    data.write_root_state(lm.quat_apply(turn, data.root_pos_w) + torch.tensor([0.5, -1.0, 0.0]),
                          lm.quat_mul(turn, data.root_quat_w))
    env.sim.forward()
    # the robot is the reference moved rigidly by a heading turn and a horizontal shift: the relative
    # reference moves with it
    # reference, up to how closely the robot sat on it before the move (clip interpolation: ~1e-4)
    torch.testing.assert_close(cmd.body_pos_relative_w, cmd.robot_body_pos_w, atol=1e-3, rtol=0)
    assert (lm.quat_error_magnitude(cmd.body_quat_relative_w, cmd.robot_body_quat_w) < 2e-3).all()
    far = (cmd.body_pos_w - cmd.robot_body_pos_w).norm(dim=-1)
    assert far.mean() > 0.3  # while the world-frame reference stayed behind


# ---------------------------------------------------------------------- start sampling
def test_sampler_bins_and_uniform_modes():
    s = MotionSampler(torch.tensor([10.0, 2.5]), torch.tensor([1.0, 1.0]), mode="uniform")
    assert s.num_bins == 10 + 3
    torch.testing.assert_close(s.probabilities().sum(), torch.tensor(1.0))
    torch.testing.assert_close(s.probabilities()[:10], torch.full((10,), 0.05))  # half the mass per clip
    clips, times = s.sample(4000)
    assert ((times >= 0) & (times <= torch.tensor([10.0, 2.5])[clips])).all()
    assert abs(float((clips == 1).float().mean()) - 0.5) < 0.05
    torch.testing.assert_close(s.bin_of(torch.tensor([0, 0, 1, 1]), torch.tensor([0.0, 9.99, 0.9, 2.5])),
                               torch.tensor([0, 9, 11, 12]))
    start = MotionSampler(torch.tensor([10.0]), torch.tensor([1.0]), mode="start")
    assert (start.sample(16)[1] == 0).all()
    with pytest.raises(ValueError, match="sampling_mode"):
        MotionSampler(torch.tensor([10.0]), torch.tensor([1.0]), mode="random")


def test_adaptive_sampling_shifts_toward_failing_bins():
    s = MotionSampler(torch.tensor([10.0]), torch.tensor([1.0]), mode="adaptive", kernel_size=3,
                      kernel_lambda=0.5, uniform_ratio=0.1, alpha=0.01)
    torch.testing.assert_close(s.probabilities(), torch.full((10,), 0.1))
    assert float(s.entropy()) == pytest.approx(1.0)
    clips = torch.zeros(8, dtype=torch.long)
    times = torch.tensor([6.5, 6.2, 6.9, 6.1, 2.0, 3.0, 8.5, 0.5])
    failed = torch.tensor([True, True, True, True, False, False, False, False])
    s.record_failures(clips, times, failed)
    s.step()
    p = s.probabilities()
    # all failures in bin 6; the kernel gives bins 5 and 4 (earlier starts) 1/2 and 1/4 of its weight
    expected = 0.9 * torch.tensor([0, 0, 0, 0, 0.25, 0.5, 1.0, 0, 0, 0]) / 1.75 + 0.01
    torch.testing.assert_close(p, expected)
    assert p[6] > 0.1 and p[7] == pytest.approx(0.01)
    assert float(s.entropy()) < 0.8
    _, start = s.sample(2000)
    assert float(((start >= 6) & (start < 7)).float().mean()) > 0.4
    # per clip: a failure at the start of clip 1 moves clip 1's bins only (the kernel stays within the
    # clip), and each clip keeps its weight's share of the starts
    two = MotionSampler(torch.tensor([3.0, 3.0]), torch.tensor([1.0, 3.0]), mode="adaptive", kernel_size=3,
                        uniform_ratio=0.1)
    two.record_failures(torch.tensor([1]), torch.tensor([0.5]), torch.tensor([True]))
    two.step()
    q = two.probabilities()
    torch.testing.assert_close(q[:3], torch.full((3,), 0.25 / 3))  # clip 0 untouched: uniform over its bins
    torch.testing.assert_close(q[3:], 0.75 * torch.tensor([0.9 + 0.1 / 3, 0.1 / 3, 0.1 / 3]))
    clips, _ = two.sample(20000)
    assert abs(float((clips == 1).float().mean()) - 0.75) < 0.02
    # failures fade with the moving average, but the ranking remains
    for _ in range(100):
        s.step()
    assert s.failures[6] == pytest.approx(0.01 * 4 * 0.99**100, rel=1e-4)


def test_failures_in_the_env_raise_their_bin(env):
    cmd = env.command_manager.get_term("motion")
    env.reset()
    cmd.sampler.failures.zero_()
    uniform = 1.0 / cmd.sampler.num_bins
    mask = torch.tensor([True, True, False, False])
    cmd.set_motion_time(torch.tensor([5.5, 5.7, 5.5, 1.0]))
    terminated = torch.tensor([True, True, True, False])  # world 2 is not resetting
    cmd.reset(mask, terminated)
    cmd.compute(env.step_dt)
    p = cmd.sampling_probabilities
    # bin 5 failed; the default kernel (3 bins, lambda 0.8) also raises bins 4 and 3 before it
    assert p[5] > p[4] > p[3] > 2 * uniform and p[1] < uniform and p[6] < uniform
    cmd.metrics["sampling_entropy"].fill_(2.0)
    cmd.update_metrics(ending=torch.tensor([False, True, False, False]))  # world 1 keeps its metrics
    assert float(cmd.metrics["sampling_entropy"][0]) < 0.9 and float(cmd.metrics["sampling_entropy"][1]) == 2.0
    cmd.sampler.failures.zero_()


def test_metrics_are_the_errors_the_rewards_judged():
    """A step's metrics compare the state its physics produced with the reference its rewards used
    (before the clock advances); a world whose episode ends keeps those of its last full step."""
    env = locomimic.make("Tracking-Flat-G1", num_envs=2, cfg=quiet_tracking_cfg(pushes=False, sampling_mode="start"))
    env.reset()
    data = env.scene["robot"].data
    data.write_root_state(data.root_pos_w + torch.tensor([0.1, 0.0, 0.0]), data.root_quat_w)  # 10 cm off
    env.sim.forward()
    env.step(torch.zeros(2, 29))
    cmd = env.command_manager.get_term("motion")
    k = env.reward_manager.term_names.index("motion_global_anchor_pos")
    kernel = env.reward_manager.step_reward[:, k] / (env.reward_manager.cfgs["motion_global_anchor_pos"].weight * env.step_dt)
    error = 0.3 * (-kernel.log()).sqrt()  # the kernel is exp(-error^2 / 0.3^2)
    assert (error > 0.05).all()
    torch.testing.assert_close(cmd.metrics["error_anchor_pos"], error, atol=1e-4, rtol=1e-3)
    before = cmd.metrics["error_anchor_pos"].clone()
    env.episode_length_buf[1] = env.max_episode_length - 1  # world 1 times out in the next step
    _, _, _, truncated, _ = env.step(torch.zeros(2, 29))
    assert truncated.tolist() == [False, True]
    assert cmd.metrics["error_anchor_pos"][0] != before[0] and cmd.metrics["error_anchor_pos"][1] == before[1]


# ---------------------------------------------------------------------- motion files
def test_motion_file_of_the_env_config(tmp_path):
    clip = load_npz(default_walk_clip_path())
    short = dataclasses.replace(clip, **{f: getattr(clip, f)[:101] for f in CLIP_FIELDS})
    path = save_npz(short, tmp_path / "short.npz")
    cfg = quiet_tracking_cfg(pushes=False)
    cfg.motion_file = str(path)
    env = locomimic.make("Tracking-Flat-G1", num_envs=2, cfg=cfg)
    cmd = env.command_manager.get_term("motion")
    assert float(cmd.motion.durations[0]) == pytest.approx(2.0)
    assert cmd.sampler.num_bins == 2

    cfg.motion_file = str(tmp_path / "walk.csv")
    (tmp_path / "walk.csv").write_text("0\n")
    with pytest.raises(MotionFormatError, match="convert the CSV first"):
        locomimic.make("Tracking-Flat-G1", num_envs=1, cfg=cfg)
    cfg.motion_file = str(tmp_path / "missing.npz")
    with pytest.raises(MotionFormatError, match="missing.npz.*no such file"):
        locomimic.make("Tracking-Flat-G1", num_envs=1, cfg=cfg)


def test_lafan1_clip_tracks_from_its_start(tmp_path, shared_dir):
    csv = shared_dir / LAFAN_CSV
    if not csv.is_file():
        pytest.skip(f"{csv} is absent")
    path = tmp_path / "dance.npz"
    convert_csv(csv, path)
    cfg = quiet_tracking_cfg(pushes=False, sampling_mode="start")
    cfg.motion_file = str(path)
    env = locomimic.make("Tracking-Flat-G1", num_envs=2, cfg=cfg)
    env.reset()
    cmd = env.command_manager.get_term("motion")
    assert float(cmd.motion.durations[0]) > 100 and cmd.sampler.num_bins > 100
    data = env.scene["robot"].data
    torch.testing.assert_close(data.root_pos_w, cmd.root_pos_w, atol=1e-6, rtol=0)
    limits = data.soft_joint_pos_limits  # the dance may reach past the soft limits; reset clamps it
    torch.testing.assert_close(data.joint_pos, torch.maximum(torch.minimum(cmd.joint_pos, limits[..., 1]), limits[..., 0]))


def test_bad_body_names_fail_at_start_up():
    cfg = quiet_tracking_cfg(pushes=False, body_names=("pelvis", "left_hand_link"))
    with pytest.raises(ValueError, match="left_hand_link"):
        locomimic.make("Tracking-Flat-G1", num_envs=1, cfg=cfg)


# ---------------------------------------------------------------------- play
def test_play_variant_draws_the_reference_as_a_ghost():
    env = locomimic.make("Tracking-Flat-G1-Play", num_envs=2)
    assert env.cfg.events["push_robot"] is None and not env.cfg.observations["policy"].enable_corruption
    env.reset()
    for _ in range(3):
        env.step(torch.zeros(2, 29))
    cmd = env.command_manager.get_term("motion")
    ghost = env.scene["ghost"]
    model = env.scene.mj_model
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in ghost.geom_ids)
    assert ghost.actuator_ids == []
    qpos = env.sim.data.qpos
    torch.testing.assert_close(qpos[:, ghost.data.joint_qpos_adr], cmd.joint_pos)
    torch.testing.assert_close(qpos[:, ghost.root_qpos_adr : ghost.root_qpos_adr + 3], cmd.root_pos_w)
    assert env.observation_dims == {"policy": 160, "critic": 286}


def test_reset_noise_rotation_is_yaw_pitch_roll():
    # quat_from_euler_xyz (used for the reset pose noise) is q_z(yaw) q_y(pitch) q_x(roll)
    roll, pitch, yaw = torch.tensor([0.3, -1.0]), torch.tensor([-0.2, 0.4]), torch.tensor([1.1, 3.0])
    axis = lambda i: torch.eye(3)[i].expand(2, 3)  # noqa: E731
    expected = lm.quat_mul(lm.quat_from_angle_axis(yaw, axis(2)),
                           lm.quat_mul(lm.quat_from_angle_axis(pitch, axis(1)), lm.quat_from_angle_axis(roll, axis(0))))
    torch.testing.assert_close(lm.quat_from_euler_xyz(roll, pitch, yaw), expected)
