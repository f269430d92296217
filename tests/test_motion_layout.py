"""Motion files of other tools: each foreign layout is built here from our own walk clip and loaded back.

No third-party data: the mjlab layout (no names), the whole-qpos layout with extra bodies, permuted
names and xyzw quaternions are all rewritten from the embedded synthesized walk.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import torch

from locomimic.cli.motion import main as motion_cli
from locomimic.motions import MotionFormatError, MotionLibrary, load_npz
from locomimic.motions.formats import ARRAY_FIELDS, BODY_FIELDS
from locomimic.motions.synth import default_walk_clip_path
from locomimic.robots.unitree_g1 import BODY_NAMES, JOINT_NAMES
from locomimic.tasks.tracking.mdp import TRACKED_BODY_NAMES
from locomimic.utils.math import quat_apply_inverse

EXTRA_BODIES = ("head_link", "imu_link", "left_rubber_hand")


@pytest.fixture(scope="module")
def walk() -> dict[str, np.ndarray]:
    """Our own file's arrays, 60 frames of the walk (both feet move in them)."""
    clip = load_npz(default_walk_clip_path())
    arrays = {k: getattr(clip, k)[100:160] for k in ARRAY_FIELDS}
    arrays.update(fps=np.array([clip.fps]), joint_names=np.array(clip.joint_names),
                  body_names=np.array(clip.body_names))
    return arrays


def write(path, arrays: dict[str, np.ndarray], **overrides) -> str:
    """An NPZ of ``arrays`` where ``overrides`` replace (value) or drop (None) keys."""
    out = dict(arrays)
    for k, v in overrides.items():
        if v is None:
            out.pop(k)
        else:
            out[k] = v
    np.savez(path, **out)
    return str(path)


def qpos_layout(walk: dict[str, np.ndarray], keep_root_body: bool = True) -> dict[str, np.ndarray]:
    """``joint_pos`` = qpos [T, 36], ``joint_vel`` = qvel [T, 35] (root angular velocity in the root frame, as
    MuJoCo's), extra bodies, and the body axis shuffled."""
    root_ang_vel_b = quat_apply_inverse(torch.from_numpy(walk["body_quat_w"][:, 0]),
                                        torch.from_numpy(walk["body_ang_vel_w"][:, 0])).numpy()
    out = dict(walk)
    out["joint_pos"] = np.concatenate([walk["body_pos_w"][:, 0], walk["body_quat_w"][:, 0], walk["joint_pos"]], 1)
    out["joint_vel"] = np.concatenate([walk["body_lin_vel_w"][:, 0], root_ang_vel_b, walk["joint_vel"]], 1)
    names = [*walk["body_names"].tolist(), *EXTRA_BODIES]
    order = np.random.default_rng(0).permutation(len(names))
    if not keep_root_body:
        order = order[order != 0]
    for k in BODY_FIELDS:  # the extra links get some pose of their own: the torso's
        out[k] = np.concatenate([walk[k], np.repeat(walk[k][:, 15:16], len(EXTRA_BODIES), 1)], 1)[:, order]
    out["body_names"] = np.asarray(names)[order]
    return out


def assert_same_clip(clip, walk: dict[str, np.ndarray], atol: float = 0.0) -> None:
    for k in ARRAY_FIELDS:
        np.testing.assert_allclose(getattr(clip, k), walk[k], atol=atol, rtol=0, err_msg=k)


def test_our_own_file_passes_the_check_quietly(tmp_path, walk):
    path = write(tmp_path / "ours.npz", walk)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clip = load_npz(path)
    assert clip.layout.name == "named" and clip.layout.assumed == [] and clip.layout.quat_order == "wxyz"
    assert clip.layout.check.passed and clip.layout.check.num_bodies == 30 and clip.layout.check.num_frames == 60
    assert clip.layout.check.pos_error < 1e-5  # float32 storage


def test_mjlab_file_without_names_assumes_the_g1_order_says_so_and_checks_it(tmp_path, walk):
    path = write(tmp_path / "mjlab.npz", walk, joint_names=None, body_names=None)
    notice = (r"mjlab\.npz: no joint_names / body_names stored; assuming the G1 model order \(29 joints "
              r"left_hip_pitch_joint \.\. right_wrist_yaw_joint, 30 bodies pelvis \.\. right_wrist_yaw_link\); "
              r"forward kinematics agrees on 60 frames")
    with pytest.warns(UserWarning, match=notice) as caught:
        clip = load_npz(path, joint_names=JOINT_NAMES, body_names=BODY_NAMES)
    assert len(caught) == 1 and "\n" not in str(caught[0].message)  # one line
    assert clip.layout.name == "unnamed" and clip.layout.assumed == ["joint_names", "body_names"]
    assert_same_clip(clip, walk)
    # the tracking command asks for a subset by name: selected from the assumed order
    with pytest.warns(UserWarning, match="assuming the G1 model order"):
        lib = MotionLibrary([path], joint_names=JOINT_NAMES, body_names=TRACKED_BODY_NAMES)
    torso = list(BODY_NAMES).index("torso_link")
    np.testing.assert_array_equal(lib.body_pos_w[:, lib.body_indices(["torso_link"])[0]].numpy(),
                                  walk["body_pos_w"][:, torso])


def test_file_without_names_in_another_order_fails_naming_the_worst_body(tmp_path, walk):
    # joints in another order than the G1 model's (as an Isaac Lab tool writes them), no names to say so
    other = sorted(range(29), key=lambda j: j % 3)
    path = write(tmp_path / "other.npz", walk, joint_pos=walk["joint_pos"][:, other],
                 joint_vel=walk["joint_vel"][:, other], joint_names=None, body_names=None)
    with pytest.raises(MotionFormatError) as e:
        load_npz(path)
    message = str(e.value)
    assert "\n" not in message and message.startswith(f"{path}: forward kinematics")
    assert re.search(r"body '\w+' is \d+\.\d+ m from where the file has it", message)
    assert "stores no joint_names / body_names and is not in the G1 model order assumed: store the names" in message


def test_permuted_joint_names_are_caught_naming_the_worst_body_and_its_error(tmp_path, walk):
    names = walk["joint_names"].copy()
    knee, hip = list(JOINT_NAMES).index("left_knee_joint"), list(JOINT_NAMES).index("left_hip_pitch_joint")
    names[[knee, hip]] = names[[hip, knee]]  # the names swapped, the columns not
    path = write(tmp_path / "permuted.npz", walk, joint_names=names)
    with pytest.raises(MotionFormatError) as e:
        load_npz(path, joint_names=JOINT_NAMES)
    m = re.search(r"body '(\w+)' is (\d+\.\d+) m from where the file has it \(frame \d+\)", str(e.value))
    assert m and m.group(1).startswith("left_") and float(m.group(2)) > 0.1
    assert "joint_names do not match the joint_pos columns" in str(e.value)
    loaded = load_npz(path, check_kinematics=False)  # the user's call: the check can be turned off
    assert loaded.layout.check is None and loaded.layout.check_skipped == "turned off"


@pytest.mark.parametrize("keep_root_body", [True, False])
def test_qpos_layout_with_extra_bodies_loads_by_name(tmp_path, walk, keep_root_body):
    arrays = qpos_layout(walk, keep_root_body)
    assert arrays["joint_pos"].shape[1:] == (36,) and arrays["joint_vel"].shape[1:] == (35,)
    path = write(tmp_path / "qpos.npz", arrays)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # names stored, quaternions in the format's order: nothing to say
        clip = load_npz(path, joint_names=JOINT_NAMES, body_names=BODY_NAMES)
    assert clip.layout.name == "qpos" and clip.layout.check.passed
    assert sorted(clip.layout.ignored_bodies) == sorted(EXTRA_BODIES)
    assert clip.layout.root_from_qpos == ("" if keep_root_body else "pelvis")
    assert_same_clip(clip, walk, atol=0.0 if keep_root_body else 1e-5)  # rebuilt root: float32 rounding
    bare = write(tmp_path / "qpos_bare.npz", arrays, joint_names=None)  # joints named by the G1's qpos order
    with pytest.warns(UserWarning, match="no joint_names stored; assuming the G1 model order"):
        assert load_npz(bare, joint_names=JOINT_NAMES).layout.name == "qpos"


def test_quaternion_order_is_detected_stated_or_given(tmp_path, walk):
    xyzw = walk["body_quat_w"][..., [1, 2, 3, 0]]
    path = write(tmp_path / "xyzw.npz", walk, body_quat_w=xyzw)
    with pytest.warns(UserWarning, match=r"quaternions read as xyzw \(detected by forward kinematics\)"):
        clip = load_npz(path)
    assert_same_clip(clip, walk)  # held as wxyz
    assert load_npz(path, quat_order="xyzw").layout.quat_order_from == "quat_order=xyzw"
    stated = write(tmp_path / "stated.npz", walk, body_quat_w=xyzw, quat_order=np.array("xyzw"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clip = load_npz(stated)
    assert clip.layout.quat_order_from == "the file's quat_order field"
    assert_same_clip(clip, walk)
    qpos = qpos_layout(walk)  # the root quaternion in joint_pos follows the stated order too
    qpos["joint_pos"][:, 3:7] = qpos["joint_pos"][:, [4, 5, 6, 3]]
    qpos["body_quat_w"] = qpos["body_quat_w"][..., [1, 2, 3, 0]]
    assert_same_clip(load_npz(write(tmp_path / "qx.npz", qpos, quat_order=np.array("xyzw")),
                              body_names=BODY_NAMES), walk)
    with pytest.raises(MotionFormatError, match=r"quat_order='wxyz', but the file's quat_order field says 'xyzw'"):
        load_npz(stated, quat_order="wxyz")
    with pytest.raises(MotionFormatError, match=r"quat_order='zyxw': expected one of auto, wxyz, xyzw"):
        load_npz(stated, quat_order="zyxw")
    with pytest.raises(MotionFormatError, match=r"field quat_order: expected 'wxyz' or 'xyzw', found 'xyz'"):
        load_npz(write(tmp_path / "odd.npz", walk, quat_order=np.array("xyz")))
    with pytest.raises(MotionFormatError, match=r"body '\w+' is turned \d\.\d+ rad|m from where the file has it"):
        load_npz(path, quat_order="wxyz")  # told wrong: the check says so


def test_non_unit_quaternions_are_refused(tmp_path, walk):
    with pytest.raises(MotionFormatError, match=r"body_quat_w: expected unit quaternions.*found \|q\| = 1\.1"):
        load_npz(write(tmp_path / "long.npz", walk, body_quat_w=walk["body_quat_w"] * 1.1))
    qpos = qpos_layout(walk)
    qpos["joint_pos"][7, 3:7] *= 0.5
    with pytest.raises(MotionFormatError, match=r"joint_pos \(qpos layout\): expected a unit root quaternion in "
                                                r"columns 3-6 .*found \|q\| = 0\.5 at frame 7"):
        load_npz(write(tmp_path / "short.npz", qpos))


def test_info_prints_the_layout_and_the_check(tmp_path, walk, capsys):
    path = write(tmp_path / "qpos.npz", qpos_layout(walk, keep_root_body=False))
    assert motion_cli(["info", path]) == 0
    out = capsys.readouterr().out
    assert "layout:   qpos: joint_pos holds the qpos (root position 3, root quaternion 4, 29 joints)" in out
    assert "quats:    wxyz (the format's order, confirmed by forward kinematics)" in out
    assert "root:     'pelvis' not among the bodies: its arrays are the qpos root's" in out
    ignored = next(line for line in out.splitlines() if line.startswith("ignored:"))
    assert ignored.startswith("ignored:  3 bodies not in the G1: ") and all(b in ignored for b in EXTRA_BODIES)
    assert re.search(r"check: +forward kinematics of the G1 on 60 frames agrees with 29 stored bodies", out)

    names = walk["joint_names"].copy()
    names[[0, 3]] = names[[3, 0]]
    bad = write(tmp_path / "bad.npz", walk, joint_names=names)
    assert motion_cli(["info", bad]) == 2
    captured = capsys.readouterr()
    assert re.search(r"check: +forward kinematics of the G1 on 60 frames disagrees", captured.out)
    assert captured.err.startswith(f"locomimic-motion info: error: {bad}: forward kinematics")
    assert len(captured.err.strip().splitlines()) == 1
    assert motion_cli(["info", bad, "--no-check"]) == 0
    assert "check:    skipped: turned off" in capsys.readouterr().out
