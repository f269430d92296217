"""CSV -> NPZ conversion: resampling, forward kinematics by name, finite-difference velocities."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from locomimic.cli.motion import main as motion_cli
from locomimic.motions.convert import clip_from_qpos, convert_csv, resample
from locomimic.motions.formats import MotionFormatError, load_csv, load_npz
from locomimic.robots.unitree_g1 import BODY_NAMES, FOOT_BODY_NAMES, JOINT_NAMES, g1_model
from locomimic.utils.math import quat_error_magnitude, quat_from_rotvec, quat_mul, quat_to_matrix

REAL_CSV = Path(__file__).resolve().parents[2] / "shared" / "data" / "motions" / "lafan1_g1_dance1_subject2.csv"

# the analytic motion: root translating at constant velocity and yawing at a constant rate on top of
# a fixed tilt, left knee a sinusoid, every other joint still
ROOT_VEL = np.array([0.4, -0.2, 0.05])
YAW_RATE = 0.8  # rad/s about world z
TILT = np.array([0.1, -0.05, 0.0])  # rotation vector applied in the body frame
KNEE = JOINT_NAMES.index("left_knee_joint")
KNEE_AMP, KNEE_OMEGA = 0.3, np.pi  # rad, rad/s


def analytic_root_quat(t: np.ndarray) -> np.ndarray:
    yaw = np.stack([np.cos(YAW_RATE * t / 2), 0 * t, 0 * t, np.sin(YAW_RATE * t / 2)], axis=-1)
    return quat_mul(torch.from_numpy(yaw), quat_from_rotvec(torch.from_numpy(TILT))).numpy()  # [T, 4] wxyz


def write_analytic_csv(path: Path, fps: float, duration_s: float) -> Path:
    t = np.arange(int(round(duration_s * fps)) + 1) / fps
    root_pos = np.array([0.1, 0.2, 0.78]) + t[:, None] * ROOT_VEL
    quat_wxyz = analytic_root_quat(t)
    joints = np.zeros((len(t), 29))
    joints[:, KNEE] = 0.6 + KNEE_AMP * np.sin(KNEE_OMEGA * t)
    table = np.concatenate([root_pos, quat_wxyz[:, [1, 2, 3, 0]], joints], axis=1)  # the file stores xyzw
    np.savetxt(path, table, delimiter=",", fmt="%.9f")
    return path


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return g1_model(with_actuators=False)


@pytest.mark.parametrize("input_fps, joint_atol", [(50.0, 1e-3), (30.0, 0.06)])
def test_analytic_motion_velocities(tmp_path, model, input_fps, joint_atol):
    csv = write_analytic_csv(tmp_path / "analytic.csv", input_fps, duration_s=2.0)
    clip = convert_csv(csv, tmp_path / "analytic.npz", input_fps=input_fps, output_fps=50.0, model=model)
    assert clip.fps == 50.0 and clip.num_frames == 101 and clip.duration == pytest.approx(2.0)
    assert clip.joint_names == list(JOINT_NAMES) and clip.body_names == list(BODY_NAMES)
    t = np.arange(clip.num_frames) / clip.fps
    pelvis, torso = BODY_NAMES.index("pelvis"), BODY_NAMES.index("torso_link")

    np.testing.assert_allclose(clip.body_pos_w[:, pelvis], np.array([0.1, 0.2, 0.78]) + t[:, None] * ROOT_VEL, atol=1e-5)
    root_quat_err = quat_error_magnitude(torch.from_numpy(clip.body_quat_w[:, pelvis]).double(),
                                         torch.from_numpy(analytic_root_quat(t)))
    assert root_quat_err.max() < 1e-5
    # lerp of a linear path and slerp of a constant-rate rotation are exact, so resampling costs nothing here
    np.testing.assert_allclose(clip.body_lin_vel_w[:, pelvis], np.broadcast_to(ROOT_VEL, (101, 3)), atol=1e-4)
    np.testing.assert_allclose(clip.body_ang_vel_w[:, pelvis], np.broadcast_to([0, 0, YAW_RATE], (101, 3)), atol=1e-4)
    # the torso is rigid with the pelvis (waist joints at zero): v + w x r, same w
    r = clip.body_pos_w[:, torso] - clip.body_pos_w[:, pelvis]
    np.testing.assert_allclose(clip.body_lin_vel_w[:, torso], ROOT_VEL + np.cross([0, 0, YAW_RATE], r), atol=1e-3)
    np.testing.assert_allclose(clip.body_ang_vel_w[:, torso], clip.body_ang_vel_w[:, pelvis], atol=1e-4)
    # joints: central differences are O(dt^2); after a 30 -> 50 fps lerp they are the chord slopes
    knee_vel = KNEE_AMP * KNEE_OMEGA * np.cos(KNEE_OMEGA * t)
    np.testing.assert_allclose(clip.joint_vel[1:-1, KNEE], knee_vel[1:-1], atol=joint_atol)
    others = np.delete(np.arange(29), KNEE)
    assert np.abs(clip.joint_vel[:, others]).max() == 0.0


def test_velocities_are_the_model_s_kinematics(model):
    """The clip's velocities are what MuJoCo computes for the clip's own qpos / qvel: set a robot to a frame
    (root pose and joints; root velocities and joint velocities from the clip) and every body moves at the
    clip's velocity (mj_objectVelocity, an independent read of the same kinematics)."""
    from locomimic.motions.synth import synthesize_walk

    root_pos, root_quat, joint_pos, fps = synthesize_walk(duration_s=3.0, seed=1)
    joint_pos[:, KNEE] += 0.3 * np.sin(np.arange(len(joint_pos)) / fps * 9.0)  # a fast joint too
    clip = clip_from_qpos(model, root_pos, root_quat, joint_pos, fps, JOINT_NAMES, BODY_NAMES)
    data = mujoco.MjData(model)
    pelvis = BODY_NAMES.index("pelvis")
    worst_lin = worst_ang = 0.0
    for t in range(0, clip.num_frames, 7):
        data.qpos[:3], data.qpos[3:7], data.qpos[7:] = root_pos[t], root_quat[t], joint_pos[t]
        rot = quat_to_matrix(torch.from_numpy(root_quat[t])).numpy()
        data.qvel[:3] = clip.body_lin_vel_w[t, pelvis]
        data.qvel[3:6] = rot.T @ clip.body_ang_vel_w[t, pelvis]  # MuJoCo's free joint: body-frame angular velocity
        data.qvel[6:] = clip.joint_vel[t]
        mujoco.mj_forward(model, data)
        res = np.zeros(6)
        for b, name in enumerate(BODY_NAMES):
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, model.body(name).id, res, 0)  # body frame
            worst_ang = max(worst_ang, np.abs(res[:3] - clip.body_ang_vel_w[t, b]).max())
            worst_lin = max(worst_lin, np.abs(res[3:] - clip.body_lin_vel_w[t, b]).max())
    assert worst_lin < 1e-5 and worst_ang < 1e-5
    assert np.abs(clip.body_lin_vel_w).max() > 0.5 and np.abs(clip.body_ang_vel_w).max() > 1.0  # it moves


def test_resample_interpolates_and_keeps_the_ends():
    s = np.sqrt(0.5)
    root_pos = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    root_quat = np.array([[1.0, 0, 0, 0], [s, 0, 0, s], [0.0, 0, 0, 1]])  # yaw 0, 90, 180 degrees
    joint_pos = np.array([[0.0], [2.0], [4.0]])
    pos, quat, joints = resample(root_pos, root_quat, joint_pos, input_fps=2.0, output_fps=4.0)
    np.testing.assert_allclose(pos[:, 0], [0, 0.5, 1, 1.5, 2])
    np.testing.assert_allclose(joints[:, 0], [0, 1, 2, 3, 4])
    yaw = 2 * np.arctan2(quat[:, 3], quat[:, 0])
    np.testing.assert_allclose(yaw, np.deg2rad([0, 45, 90, 135, 180]), atol=1e-9)
    # 30 -> 50 fps over 1 s: 31 frames in, 51 out, the last one on the last input frame
    t = np.linspace(0, 1, 31)[:, None]
    pos, _, _ = resample(np.hstack([t, t, t]), np.tile([1.0, 0, 0, 0], (31, 1)), t, 30.0, 50.0)
    assert pos.shape == (51, 3)
    np.testing.assert_allclose(pos[:, 0], np.linspace(0, 1, 51), atol=1e-12)


def test_joints_are_placed_by_name_not_order():
    # the model declares jb before ja; the data columns say ja, jb
    xml = """
    <mujoco><worldbody><body name="root"><freejoint/><geom size="0.1"/>
      <body name="cb" pos="0 0 1"><joint name="jb" type="slide" axis="0 1 0"/><geom size="0.1"/></body>
      <body name="ca" pos="0 0 2"><joint name="ja" type="slide" axis="1 0 0"/><geom size="0.1"/></body>
    </body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    root_pos, root_quat = np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1))
    joint_pos = np.array([[0.1, 0.2]] * 3)
    clip = clip_from_qpos(m, root_pos, root_quat, joint_pos, fps=10.0, joint_names=["ja", "jb"], body_names=["ca", "cb"])
    np.testing.assert_allclose(clip.body_pos_w[0], [[0.1, 0, 2], [0, 0.2, 1]], atol=1e-7)
    default = clip_from_qpos(m, root_pos, root_quat, joint_pos, fps=10.0)
    assert default.joint_names == ["jb", "ja"] and default.body_names == ["root", "cb", "ca"]
    np.testing.assert_allclose(default.body_pos_w[0], [[0, 0, 0], [0, 0.1, 1], [0.2, 0, 2]], atol=1e-7)
    with pytest.raises(ValueError, match="joint 'jc' is not in the model"):
        clip_from_qpos(m, root_pos, root_quat, joint_pos, fps=10.0, joint_names=["ja", "jc"])
    with pytest.raises(ValueError, match="body 'hand' is not in the model"):
        clip_from_qpos(m, root_pos, root_quat, joint_pos, fps=10.0, body_names=["hand"])


def test_cli_convert(tmp_path, capsys):
    csv = write_analytic_csv(tmp_path / "walk.csv", 30.0, duration_s=1.0)
    assert motion_cli(["convert", str(csv), "-o", str(tmp_path / "out.npz"), "--input-fps", "30", "--output-fps", "50"]) == 0
    assert "51 frames at 50 fps" in capsys.readouterr().out
    assert load_npz(tmp_path / "out.npz").num_frames == 51
    (tmp_path / "bad.csv").write_text("1,2,3\n")
    assert motion_cli(["convert", str(tmp_path / "bad.csv")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv:1: expected 36 columns" in err and "Traceback" not in err
    assert not (tmp_path / "bad.npz").exists()


# --- the real LAFAN1 dance clip -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def dance(tmp_path_factory, model):
    if not REAL_CSV.is_file():
        pytest.skip("shared LAFAN1 clip not present")
    path = tmp_path_factory.mktemp("dance") / "dance1_subject2.npz"
    return convert_csv(REAL_CSV, path, input_fps=30, output_fps=50, model=model), path


def sole_height(model: mujoco.MjModel, clip, body_name: str) -> np.ndarray:
    """Lowest point ``[T]`` of the collision geoms of one body, placed by the clip's body poses."""
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
    b = clip.body_names.index(body_name)
    rot_w = quat_to_matrix(torch.from_numpy(clip.body_quat_w[:, b]).double()).numpy()  # [T, 3, 3]
    lowest = []
    for g in np.flatnonzero(model.geom_bodyid == body_id):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # visual only
        size, gtype = model.geom_size[g], model.geom_type[g]
        if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:  # the lowest point is an end sphere's bottom
            local, radius = np.array([[0, 0, -size[1]], [0, 0, size[1]]]), size[0]
        elif gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            local, radius = np.zeros((1, 3)), size[0]
        elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
            local, radius = np.array(np.meshgrid(*[[-s, s] for s in size[:3]])).reshape(3, -1).T, 0.0
        else:
            raise AssertionError(f"foot geom type {gtype} not handled")
        rot_g = quat_to_matrix(torch.from_numpy(model.geom_quat[g])).numpy()
        points_b = model.geom_pos[g] + local @ rot_g.T  # [K, 3] in the body frame
        z_w = clip.body_pos_w[:, b, None, 2] + np.einsum("tj,kj->tk", rot_w[:, 2], points_b)  # [T, K]
        lowest.append(z_w.min(axis=1) - radius)
    return np.min(lowest, axis=0)


def test_real_clip_feet_touch_the_floor_in_stance(dance, model):
    clip, _ = dance
    heights = np.stack([sole_height(model, clip, name) for name in FOOT_BODY_NAMES])  # [2, T]
    feet = [clip.body_names.index(n) for n in FOOT_BODY_NAMES]
    speeds = np.linalg.norm(clip.body_lin_vel_w[:, feet], axis=-1).T  # [2, T]
    lowest_foot = heights.argmin(axis=0)
    stance = (speeds < 0.1) & (lowest_foot == np.arange(2)[:, None])  # [2, T]
    assert stance.any(axis=0).mean() > 0.3, "too few stance frames to judge"
    h = heights[stance]
    # measured on this clip: stance soles span -2.7 .. +2.0 cm around z=0, median |h| 0.4 cm
    assert np.abs(h).max() < 0.03
    assert np.median(np.abs(h)) < 0.01


def test_real_clip_velocities_integrate_to_positions(dance):
    clip, _ = dance
    dt = 1.0 / clip.fps
    pos = clip.body_pos_w.astype(np.float64)
    vel = clip.body_lin_vel_w.astype(np.float64)
    # trapezoid integration of the velocities follows the positions over the whole 131 s, no drift
    integrated = pos[0] + np.concatenate([np.zeros_like(pos[:1]), np.cumsum((vel[1:] + vel[:-1]) / 2 * dt, axis=0)])
    err = np.linalg.norm(integrated - pos, axis=-1)
    # measured: 6.4 cm max (fast wrists), 1.4 mm median: the velocities are the kinematic chain's at each
    # frame (the simulator's for that qpos / qvel), not chords of the positions, so they integrate to them
    # only up to the curvature of the resampled path
    assert err.max() < 0.08 and np.median(err) < 2e-3
    joints = clip.joint_pos.astype(np.float64)
    joint_vel = clip.joint_vel.astype(np.float64)
    steps = np.cumsum((joint_vel[1:] + joint_vel[:-1]) / 2 * dt, axis=0)
    integrated = joints[0] + np.concatenate([np.zeros_like(joints[:1]), steps])
    assert np.median(np.abs(integrated - joints)) < 3e-3  # measured 1.3 mrad

    pelvis = clip.body_names.index("pelvis")
    quat = torch.from_numpy(clip.body_quat_w[:, pelvis]).double()
    omega = torch.from_numpy(clip.body_ang_vel_w[:, pelvis]).double()
    steps = quat_from_rotvec((omega[1:] + omega[:-1]) / 2 * dt)
    integrated_q = [quat[0]]
    for step in steps:
        integrated_q.append(quat_mul(step, integrated_q[-1]))
    assert quat_error_magnitude(torch.stack(integrated_q), quat).max() < 0.03  # measured 0.017 rad, whole clip

    # and exactly where the velocity is a central difference of the state: the root's position and the
    # joints (qvel); each spans two frames, so leapfrog from frames 0 and 1 rebuilds all
    for x, v in ((pos[:, pelvis], vel[:, pelvis]), (joints, joint_vel)):
        leap = 2 * dt * v[1:-1]  # moves frame t-1 to frame t+1
        rebuilt = np.empty_like(x)
        rebuilt[0::2] = x[0] + np.concatenate([np.zeros_like(x[:1]), np.cumsum(leap[0::2], axis=0)])[: len(x[0::2])]
        rebuilt[1::2] = x[1] + np.concatenate([np.zeros_like(x[:1]), np.cumsum(leap[1::2], axis=0)])[: len(x[1::2])]
        assert np.abs(rebuilt - x).max() < 2e-4


def test_real_clip_resampling_and_round_trip(dance):
    clip, path = dance
    root_pos, root_quat, joint_pos = load_csv(REAL_CSV)
    assert clip.num_frames == int((len(root_pos) - 1) / 30 * 50) + 1
    # every 0.1 s the 50 fps grid meets the 30 fps one: output frame 5k is input frame 3k
    pelvis = clip.body_names.index("pelvis")
    np.testing.assert_allclose(clip.body_pos_w[::5, pelvis], root_pos[::3][: len(clip.body_pos_w[::5])], atol=1e-6)
    np.testing.assert_allclose(clip.joint_pos[::5], joint_pos[::3][: len(clip.joint_pos[::5])], atol=1e-6)
    loaded = load_npz(path, joint_names=JOINT_NAMES, body_names=BODY_NAMES)
    for field in ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w"):
        np.testing.assert_array_equal(getattr(loaded, field), getattr(clip, field), err_msg=field)
    assert loaded.fps == clip.fps and loaded.joint_names == clip.joint_names and loaded.body_names == clip.body_names


def test_convert_fails_on_a_model_without_the_joints(tmp_path):
    csv = write_analytic_csv(tmp_path / "c.csv", 30.0, duration_s=0.2)
    m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    message = r"c\.csv: clip_from_qpos: joint 'left_hip_pitch_joint' is not in the model"
    with pytest.raises(MotionFormatError, match=message):
        convert_csv(csv, tmp_path / "c.npz", model=m)
