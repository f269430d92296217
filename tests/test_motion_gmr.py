"""GMR pickles (``motions/gmr.py``): ``locomimic-motion convert`` turns GMR's documented layout into the motion
NPZ by forward kinematics and ``info`` names it; a pickle is read without running code, and every refusal
is one line naming the file (and the key).

The GMR files are written here from the embedded synthesized walk, as GMR would write them: ``root_rot``
xyzw, ``local_body_pos`` the bodies with the root at the origin, unrotated.
"""

from __future__ import annotations

import collections
import os
import pathlib
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from locomimic.cli.motion import main as motion_cli
from locomimic.deploy.frames import quat_apply_inverse, quat_error_magnitude
from locomimic.motions import MotionClip, load_npz
from locomimic.motions.synth import default_walk_clip_path
from locomimic.robots.unitree_g1 import JOINT_NAMES

FRAMES = 40  # 0.8 s of the walk at 50 fps: stepping, so every joint moves
STAND = "0,0,0.79,0,0,0,1," + ",".join(["0"] * 29)
"""A CSV row: the pelvis 0.79 m up, upright (quaternion x y z w), every joint at 0."""


def one_line(err: str) -> str:
    """The single error line of a refused command (no traceback, nothing else on stderr)."""
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


@pytest.fixture(scope="module")
def walk() -> MotionClip:
    return load_npz(default_walk_clip_path())


def gmr_payload(clip: MotionClip, frames: slice = slice(100, 100 + FRAMES), **overrides) -> dict:
    """The dict GMR pickles for ``clip``'s frames: root, root_rot xyzw, dof_pos, local_body_pos, names."""
    pos, quat = clip.body_pos_w[frames].astype(np.float64), clip.body_quat_w[frames].astype(np.float64)
    root_pos, root_quat = pos[:, 0], quat[:, 0]  # the pelvis, the free joint's body
    payload = {
        "fps": int(clip.fps),
        "root_pos": root_pos.astype(np.float32),
        "root_rot": root_quat[:, [1, 2, 3, 0]].astype(np.float32),  # GMR stores xyzw
        "dof_pos": clip.joint_pos[frames].copy(),
        "local_body_pos": quat_apply_inverse(root_quat[:, None], pos - root_pos[:, None]).astype(np.float32),
        "link_body_list": list(clip.body_names),
    }
    payload.update(overrides)
    return payload


def write_pickle(path: Path, payload) -> Path:
    with open(path, "wb") as f:
        pickle.dump(payload, f)
    return path


# ---------------------------------------------------------------------- a GMR file converts
def test_a_gmr_file_converts_to_the_clip_it_came_from(tmp_path, walk, capsys):
    pkl = write_pickle(tmp_path / "walk.pkl", gmr_payload(walk, robot="unitree_g1", method="gmr"))
    out = tmp_path / "walk.npz"
    assert motion_cli(["convert", str(pkl), "-o", str(out), "--output-fps", "50"]) == 0
    assert f"{FRAMES} frames at 50 fps" in capsys.readouterr().out
    clip = load_npz(out)  # the NPZ reader's own forward-kinematics check runs too
    ref = slice(100, 100 + FRAMES)
    assert clip.joint_names == list(JOINT_NAMES) and clip.body_names == walk.body_names and clip.fps == 50.0
    np.testing.assert_allclose(clip.joint_pos, walk.joint_pos[ref], atol=1e-6)
    # every body recomputed by forward kinematics lands where the walk has it
    np.testing.assert_allclose(clip.body_pos_w, walk.body_pos_w[ref], atol=1e-5)
    rot_err = quat_error_magnitude(clip.body_quat_w.astype(np.float64), walk.body_quat_w[ref].astype(np.float64))
    assert rot_err.max() < 1e-5
    # velocities are derived (central differences inside): the walk's own, away from the cut ends
    np.testing.assert_allclose(clip.body_lin_vel_w[1:-1], walk.body_lin_vel_w[ref][1:-1], atol=1e-3)
    np.testing.assert_allclose(clip.body_ang_vel_w[1:-1], walk.body_ang_vel_w[ref][1:-1], atol=1e-2)
    np.testing.assert_allclose(clip.joint_vel[1:-1], walk.joint_vel[ref][1:-1], atol=1e-3)


def test_a_gmr_file_is_resampled_from_the_rate_it_states(tmp_path, walk, capsys):
    every_other = slice(100, 100 + FRAMES, 2)  # 20 frames at 25 fps
    pkl = write_pickle(tmp_path / "walk25.pkl", gmr_payload(walk, every_other, fps=25.0))
    out = tmp_path / "walk.npz"
    assert motion_cli(["convert", str(pkl), "-o", str(out)]) == 0  # --output-fps 50 by default
    clip = load_npz(out)
    assert clip.num_frames == 2 * (FRAMES // 2 - 1) + 1
    np.testing.assert_allclose(clip.body_pos_w[::2], walk.body_pos_w[every_other], atol=1e-5)
    capsys.readouterr()
    assert motion_cli(["convert", str(pkl), "-o", str(out), "--input-fps", "30"]) == 2
    assert one_line(capsys.readouterr().err).endswith(
        f"error: {pkl}: --input-fps 30 contradicts the file's fps 25 (a GMR file states its rate: leave "
        f"--input-fps out)"
    )


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_every_pickle_protocol_reads_to_the_same_motion(tmp_path, walk, protocol):
    from locomimic.motions.gmr import read_gmr

    payload = gmr_payload(walk, fps=np.float64(50.0), link_body_list=np.asarray(walk.body_names))  # numpy scalars too
    path = tmp_path / "walk.pkl"
    path.write_bytes(pickle.dumps(payload, protocol=protocol))
    motion = read_gmr(path)
    assert motion.fps == 50.0 and motion.body_names == walk.body_names and motion.other_keys == []
    np.testing.assert_array_equal(motion.joint_pos, payload["dof_pos"])
    np.testing.assert_allclose(motion.root_quat, walk.body_quat_w[100:100 + FRAMES, 0], atol=1e-6)  # wxyz


def test_info_names_a_gmr_file_and_its_check(tmp_path, walk, capsys):
    pkl = write_pickle(tmp_path / "walk.pkl", gmr_payload(walk, robot="unitree_g1"))
    assert motion_cli(["info", str(pkl)]) == 0
    out = capsys.readouterr().out
    assert f"file:     {pkl}\nformat:   GMR pickle: root_pos [{FRAMES}, 3]" in out
    assert "quats:    root_rot read as xyzw (GMR's order)" in out
    assert "other:    1 other key(s), ignored: robot" in out
    assert f"frames:   {FRAMES}\nduration: 0.780 s" in out
    assert f"check:    forward kinematics of the G1 from dof_pos on {FRAMES} frames agrees with local_body_pos " \
           f"of 30 bodies" in out
    # GMR's single-clip scripts store no bodies: nothing to check, still a GMR file
    bare = write_pickle(tmp_path / "bare.pkl", gmr_payload(walk, local_body_pos=None, link_body_list=None))
    assert motion_cli(["info", str(bare)]) == 0
    assert "check:    skipped: the file stores no local_body_pos / link_body_list" in capsys.readouterr().out


def test_dof_pos_in_another_joint_order_is_refused_by_the_check(tmp_path, walk, capsys):
    payload = gmr_payload(walk)
    left, right = JOINT_NAMES.index("left_knee_joint"), JOINT_NAMES.index("right_knee_joint")
    payload["dof_pos"][:, [left, right]] = payload["dof_pos"][:, [right, left]]
    pkl, out = write_pickle(tmp_path / "swapped.pkl", payload), tmp_path / "swapped.npz"
    assert motion_cli(["convert", str(pkl), "-o", str(out)]) == 2
    err = one_line(capsys.readouterr().err)
    assert f"error: {pkl}: forward kinematics of the G1 from dof_pos does not reproduce local_body_pos: body " in err
    assert "ankle" in err and "--no-check skips this check" in err and not out.exists()
    assert motion_cli(["info", str(pkl)]) == 2  # the report, then the same line
    assert "check:    forward kinematics of the G1 from dof_pos on 40 frames disagrees" in capsys.readouterr().out
    assert motion_cli(["convert", str(pkl), "-o", str(out), "--no-check"]) == 0 and out.is_file()


def test_a_wxyz_root_rot_is_named_and_read_with_the_option(tmp_path, walk):
    payload = gmr_payload(walk)
    payload["root_rot"] = payload["root_rot"][:, [3, 0, 1, 2]]  # what older GMR scripts saved
    pkl, out = write_pickle(tmp_path / "wxyz.pkl", payload), tmp_path / "wxyz.npz"
    with pytest.warns(UserWarning, match=r"root_rot read as xyzw tilts the root .* pass --quat-order wxyz"):
        assert motion_cli(["convert", str(pkl), "-o", str(out)]) == 0
    assert motion_cli(["convert", str(pkl), "-o", str(out), "--quat-order", "wxyz"]) == 0
    np.testing.assert_allclose(load_npz(out).body_pos_w, walk.body_pos_w[100:100 + FRAMES], atol=1e-5)


# ---------------------------------------------------------------------- a pickle runs no code
class _WritesAFile:
    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return pathlib.Path.write_text, (self.path, "pwned")


class _RunsAShell:
    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return os.system, (f"touch {self.path}",)


@pytest.mark.parametrize("payload_class, qualified", [(_WritesAFile, "pathlib.Path.write_text"),
                                                      (_RunsAShell, f"{os.system.__module__}.system")])
@pytest.mark.parametrize("command", ["convert", "info"])
def test_a_pickle_carrying_an_object_is_refused_without_running_it(tmp_path, walk, capsys, payload_class, qualified,
                                                                   command):
    control = tmp_path / "control"
    pickle.loads(pickle.dumps(payload_class(control)))  # plain pickle runs it: the object is a real exploit
    assert control.exists()
    marker = tmp_path / "pwned"
    pkl = write_pickle(tmp_path / "evil.pkl", gmr_payload(walk, robot=payload_class(marker)))
    assert motion_cli([command, str(pkl)]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"locomimic-motion {command}: error: {pkl}: refused to unpickle {qualified}: a GMR file holds only numpy "
        f"arrays, numbers, strings, lists and dicts, and loading anything else could run code"
    )
    assert not marker.exists() and not (tmp_path / "evil.npz").exists()


# ---------------------------------------------------------------------- every refusal names the file
def test_a_truncated_pickle_is_one_line_naming_the_file(tmp_path, walk, capsys):
    whole = pickle.dumps(gmr_payload(walk))
    for cut in (len(whole) // 2, len(whole) - 1, 0):
        pkl = tmp_path / "cut.pkl"
        pkl.write_bytes(whole[:cut])
        assert motion_cli(["convert", str(pkl)]) == 2
        why = "the file is empty" if cut == 0 else "the data ends early: a truncated file"
        assert one_line(capsys.readouterr().err) == (f"locomimic-motion convert: error: {pkl}: not a readable GMR "
                                                     f"pickle ({why})")
        assert not (tmp_path / "cut.npz").exists()


def test_a_bad_gmr_file_is_refused_before_torch_is_imported(tmp_path, walk):
    pkl = write_pickle(tmp_path / "clip.pkl", gmr_payload(walk, root_rot=np.zeros((FRAMES, 4))))
    code = ("import sys; from locomimic.cli.motion import main; rc = main(['convert', sys.argv[1]]); "
            "print(rc, 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code, str(pkl)], capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["2", "False"], out.stderr
    assert f"{pkl}: key root_rot: expected unit quaternions" in one_line(out.stderr)


@pytest.mark.parametrize("key", ["fps", "root_pos", "root_rot", "dof_pos"])
@pytest.mark.parametrize("command", ["convert", "info"])
def test_a_pickle_missing_a_key_names_the_file_and_the_key(tmp_path, walk, capsys, key, command):
    payload = gmr_payload(walk)
    del payload[key]
    pkl = write_pickle(tmp_path / "clip.pkl", payload)
    assert motion_cli([command, str(pkl)]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"locomimic-motion {command}: error: {pkl}: missing key(s) {key} (a GMR file holds fps, root_pos, "
        f"root_rot (xyzw), dof_pos, local_body_pos, link_body_list)"
    )


def _gmr(**overrides):
    return lambda path, walk: write_pickle(path, gmr_payload(walk, **overrides))


def _pickled(obj):
    return lambda path, walk: write_pickle(path, obj)


def _raw(data: bytes):
    return lambda path, walk: path.write_bytes(data)


def _nan_at(key: str, frame: int):
    def write(path, walk):
        payload = gmr_payload(walk)
        payload[key] = payload[key].copy()
        payload[key][frame] = np.nan
        write_pickle(path, payload)
    return write


BAD_INPUTS = {
    # case: (file name, writer(path, walk), what the line says after the file name, extra arguments)
    "empty": ("clip.pkl", _raw(b""), "not a readable GMR pickle (the file is empty)", []),
    "not a pickle": ("clip.pkl", _raw(b"\x80\x05garbage"), "not a readable GMR pickle", []),
    "a list": ("clip.pkl", _pickled([1, 2, 3]), "expected a GMR dict", []),
    "a dict subclass": ("clip.pkl", _pickled(collections.OrderedDict()), "refused to unpickle collections.OrderedDict",
                        []),
    "fps text": ("clip.pkl", _gmr(fps="30"), "key fps: expected a number > 0, found str", []),
    "fps 0": ("clip.pkl", _gmr(fps=0), "key fps: expected a finite number > 0", []),
    "root_pos 2-D": ("clip.pkl", _gmr(root_pos=np.zeros((FRAMES, 2))),
                     f"key root_pos: expected shape [T, 3], found [{FRAMES}, 2]", []),
    "root_rot frames": ("clip.pkl", _gmr(root_rot=np.tile([0, 0, 0, 1.0], (FRAMES - 1, 1))),
                        f"key root_rot: expected shape [T, 4] (T = {FRAMES}, the frames of root_pos), found "
                        f"[{FRAMES - 1}, 4]", []),
    "root_rot scaled": ("clip.pkl", _gmr(root_rot=np.tile([0, 0, 0, 2.0], (FRAMES, 1))),
                        "key root_rot: expected unit quaternions (|q| within 0.001 of 1), found |q| = 2 at frame 0",
                        []),
    "dof_pos nan": ("clip.pkl", _nan_at("dof_pos", 7),
                    "key dof_pos: expected finite values, found a non-finite value at frame 7", []),
    "dof_pos text": ("clip.pkl", _gmr(dof_pos="angles"), "key dof_pos: expected a numeric array [T, J]", []),
    "23 joints": ("clip.pkl", _gmr(dof_pos=np.zeros((FRAMES, 23)), local_body_pos=None),
                  "key dof_pos: expected 29 columns (the G1's joints, left_hip_pitch_joint .. right_wrist_yaw_joint), "
                  "found 23", []),
    "names count": ("clip.pkl", _gmr(link_body_list=["pelvis"]),
                    "key link_body_list: expected 30 names (the bodies of local_body_pos), found 1", []),
    "names not text": ("clip.pkl", _gmr(link_body_list=[1, 2]), "key link_body_list: expected a list of body names",
                       []),
    "input fps": ("clip.pkl", _gmr(), "--input-fps 30 contradicts the file's fps 50", ["--input-fps", "30"]),
    "missing": ("nowhere.pkl", lambda path, walk: None, "motion file not found", []),
    "csv columns": ("clip.csv", _raw(b"1,2,3\n"), "expected 36 columns", []),
    "csv bytes": ("clip.csv", _raw(b"\xff\xfe"), "expected a UTF-8 text CSV", []),
    "csv quat order": ("clip.csv", _raw(STAND.encode()), "--quat-order wxyz: a CSV's root quaternion is xyzw",
                       ["--quat-order", "wxyz"]),
}


@pytest.mark.parametrize("case", BAD_INPUTS, ids=list(BAD_INPUTS))
def test_every_convert_error_names_the_file(tmp_path, walk, capsys, case):
    name, write, says, extra = BAD_INPUTS[case]
    path = tmp_path / name
    write(path, walk)
    out = tmp_path / "out.npz"
    assert motion_cli(["convert", str(path), "-o", str(out), *extra]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"locomimic-motion convert: error: {path}") and says in line, line
    assert not out.exists()
