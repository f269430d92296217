"""G1 clips retargeted to MyoFullBody: stored bodies are forward kinematics of the stored joints, the
couplings and limits hold, the feet stay on the floor, and the NPZ loads (checked) for both variants."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from locomimic.motions import load_npz, save_npz
from locomimic.motions import retarget as rt
from locomimic.motions.synth import default_walk_clip_path
from locomimic.robots import myofullbody as mf
from locomimic.robots.myofullbody.couplings import JointCoupling
from locomimic.utils.math import quat_error_magnitude

FLOOR_TOLERANCE = 0.005
"""The lower foot of a walk is at most this far above the floor at every frame [m]; no foot goes below -1 mm."""


@pytest.fixture(scope="module")
def g1_walk():
    """Two seconds of the embedded G1 walk (its first steps), as the default clip is made from it."""
    clip = load_npz(default_walk_clip_path())
    keep = slice(40, 141)
    for field in ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w"):
        setattr(clip, field, getattr(clip, field)[keep])
    return clip


@pytest.fixture(scope="module")
def walk(g1_walk, tmp_path_factory):
    path = tmp_path_factory.mktemp("myo") / "walk_myofullbody.npz"
    save_npz(rt.retarget_g1_clip(g1_walk), path)
    return path


def _fk_errors(clip) -> tuple[float, float]:
    model = mf.myofullbody_model("full")
    data = mujoco.MjData(model)
    qpos = rt._qpos_from_clip(clip, model)
    ids = [model.body(n).id for n in clip.body_names]
    pos, quat = np.empty(clip.body_pos_w.shape), np.empty(clip.body_quat_w.shape)
    for t in range(clip.num_frames):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        pos[t], quat[t] = data.xpos[ids], data.xquat[ids]
    rot = quat_error_magnitude(torch.from_numpy(quat), torch.from_numpy(clip.body_quat_w.astype(np.float64)))
    return float(np.abs(pos - clip.body_pos_w).max()), float(rot.max())


def test_bodies_are_forward_kinematics_of_the_joints(walk):
    clip = load_npz(walk)
    assert clip.layout.check is not None and clip.layout.check.model == "MyoFullBody" and clip.layout.check.passed
    assert clip.joint_names == list(mf.joint_names("full")) and clip.body_names == list(mf.BODY_NAMES)
    pos_err, rot_err = _fk_errors(clip)  # every frame, float32 storage
    assert pos_err < 1e-5 and rot_err < 1e-4
    dt = 1.0 / clip.fps
    root = clip.body_names.index(mf.ROOT_BODY_NAME)
    np.testing.assert_allclose(clip.body_lin_vel_w[1:-1, root],
                               (clip.body_pos_w[2:, root] - clip.body_pos_w[:-2, root]) / (2 * dt), atol=1e-4)


def test_couplings_limits_and_meaning(walk, g1_walk):
    clip = load_npz(walk)
    model = mf.myofullbody_model("full")
    coupling = JointCoupling.of(model, clip.joint_names)
    assert coupling.violation(clip.joint_pos) < 1e-5
    # the joints the retarget sets keep their limits (a coupled one is where its equality puts it, which for
    # the knee's minor rotation is up to 0.3 mrad past its own range in the model)
    free = [j for j in range(len(clip.joint_names)) if j not in coupling.dependent]
    ranges = np.array([model.jnt_range[model.joint(clip.joint_names[j]).id] for j in free])
    q = clip.joint_pos[:, free]
    assert (q >= ranges[:, 0] - 1e-6).all() and (q <= ranges[:, 1] + 1e-6).all()
    q = clip.joint_pos
    column = {n: i for i, n in enumerate(clip.joint_names)}
    # a G1 walk with bent knees: both knees flexed throughout, hips flex forward when the knee is ahead
    assert (q[:, column["knee_angle_l"]] > 0.3).all() and (q[:, column["knee_angle_r"]] > 0.3).all()
    g1_knee = g1_walk.joint_pos[:, g1_walk.joint_names.index("left_knee_joint")]
    assert np.corrcoef(g1_knee, q[:, column["knee_angle_l"]])[0, 1] > 0.99
    assert np.abs(q[:, [column[n] for n in mf.FINGER_JOINT_NAMES]]).max() == 0.0
    # the root travels the G1's path scaled by the leg lengths
    g1_dx = g1_walk.body_pos_w[-1, 0, 0] - g1_walk.body_pos_w[0, 0, 0]
    root = clip.body_names.index(mf.ROOT_BODY_NAME)
    dx = clip.body_pos_w[-1, root, 0] - clip.body_pos_w[0, root, 0]
    assert dx == pytest.approx(rt.leg_scale() * g1_dx, rel=1e-4) and 1.1 < rt.leg_scale() < 1.4


def test_feet_stay_on_the_floor(walk):
    report = rt.foot_contact_report(load_npz(walk))
    assert report["lowest"] > -1e-3
    assert report["lower_foot_max"] < FLOOR_TOLERANCE  # a walk always has a foot down
    assert report["slide"] < 0.3  # m/s: planted feet slide a little where the proportions differ


def test_locked_fingers_robot_reads_the_clip(walk):
    """The clip holds the full model's joints; the 354-muscle variant selects its 82 by name."""
    clip = load_npz(walk, joint_names=mf.joint_names("locked_fingers"), body_names=list(mf.TRACKED_BODY_NAMES))
    assert clip.joint_pos.shape[1] == 82 and clip.body_pos_w.shape[1] == 17


@pytest.mark.filterwarnings("ignore:retarget_g1_clip")  # a few dance poses reach past the shoulders' limits
def test_dance_csv(shared_dir, tmp_path):
    csv = shared_dir / "data" / "motions" / "lafan1_g1_dance1_subject2.csv"
    if not csv.is_file():
        pytest.skip(f"{csv} is absent")
    rows = csv.read_text().splitlines()[:91]  # the first 3 s at 30 fps
    short = tmp_path / "dance.csv"
    short.write_text("\n".join(rows) + "\n")
    clip = rt.retarget_file(short, tmp_path / "dance_myofullbody.npz", input_fps=30, output_fps=50)
    assert clip.num_frames == 151
    loaded = load_npz(tmp_path / "dance_myofullbody.npz")
    assert loaded.layout.check.passed and _fk_errors(loaded)[0] < 1e-5
    assert rt.foot_contact_report(loaded)["lowest"] > -1e-3


def test_renders_the_retargeted_clip(walk, tmp_path):
    """``locomimic-motion render`` picks the robot by the clip's joint names: here the MyoFullBody."""
    from PIL import Image

    from locomimic.motions.render import render_clip
    from locomimic.utils.gl import gl_backend

    try:
        gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))
    out = render_clip(walk, tmp_path / "first.png", width=96, height=72, frames=[0])
    image = np.asarray(Image.open(out))
    assert image.shape == (72, 96, 3) and image.std() > 10


def test_motion_cli_retargets_and_checks(g1_walk, tmp_path, capsys):
    from locomimic.cli.motion import main

    g1_path = save_npz(g1_walk, tmp_path / "walk.npz")
    assert main(["retarget", str(g1_path)]) == 0
    out = tmp_path / "walk_myofullbody.npz"
    assert f"wrote {out}: 101 frames at 50 fps" in capsys.readouterr().out
    assert main(["info", str(out)]) == 0
    assert "forward kinematics of the MyoFullBody on 101 frames agrees with 101 stored bodies" in capsys.readouterr().out
