"""Motion NPZ and CSV formats: exact round trip, remapping by name, and errors that name file and field."""

from __future__ import annotations

import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from locomimic.cli.motion import main as motion_cli
from locomimic.motions.formats import MotionClip, MotionFormatError, load_csv, load_npz, save_npz

REAL_CSV = Path(__file__).resolve().parents[2] / "shared" / "data" / "motions" / "lafan1_g1_dance1_subject2.csv"
FIELDS = ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")


def random_clip(num_frames: int = 7, num_joints: int = 4, num_bodies: int = 3, seed: int = 0) -> MotionClip:
    rng = np.random.default_rng(seed)
    f = lambda *shape: rng.standard_normal(shape).astype(np.float32)  # noqa: E731
    quat = f(num_frames, num_bodies, 4)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return MotionClip(
        fps=50.0,
        joint_names=[f"joint_{i}" for i in range(num_joints)],
        body_names=[f"body_{i}" for i in range(num_bodies)],
        joint_pos=f(num_frames, num_joints),
        joint_vel=f(num_frames, num_joints),
        body_pos_w=f(num_frames, num_bodies, 3),
        body_quat_w=quat,
        body_lin_vel_w=f(num_frames, num_bodies, 3),
        body_ang_vel_w=f(num_frames, num_bodies, 3),
    )


def write_arrays(path: Path, clip: MotionClip, **overrides) -> Path:
    """An NPZ with the clip's arrays, where ``overrides`` replace (value) or drop (None) keys."""
    arrays = {k: getattr(clip, k) for k in FIELDS}
    arrays.update(fps=np.array([clip.fps]), joint_names=np.array(clip.joint_names), body_names=np.array(clip.body_names))
    for k, v in overrides.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    np.savez(path, **arrays)
    return path


def assert_clips_equal(a: MotionClip, b: MotionClip) -> None:
    assert a.fps == b.fps and a.joint_names == b.joint_names and a.body_names == b.body_names
    for k in FIELDS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


def test_round_trip_is_exact(tmp_path):
    clip = random_clip()
    path = save_npz(clip, tmp_path / "clip.npz")
    assert path == tmp_path / "clip.npz" and path.is_file()
    assert not list(tmp_path.glob(".*.tmp")), "temporary file left behind"
    loaded = load_npz(path)
    assert_clips_equal(clip, loaded)
    assert loaded.num_frames == 7 and loaded.duration == pytest.approx(6 / 50)
    # the BeyondMimic keys are all there, fps as a one-element array
    with np.load(path) as data:
        assert set(data.files) == {"fps", "joint_names", "body_names", *FIELDS}
        assert data["fps"].shape == (1,)


def test_permuted_file_loads_to_identical_arrays(tmp_path):
    clip = random_clip()
    save_npz(clip, tmp_path / "a.npz")
    jp, bp = [2, 0, 3, 1], [1, 2, 0]
    permuted = MotionClip(
        fps=clip.fps,
        joint_names=[clip.joint_names[i] for i in jp],
        body_names=[clip.body_names[i] for i in bp],
        **{k: getattr(clip, k)[:, jp if k.startswith("joint") else bp] for k in FIELDS},
    )
    save_npz(permuted, tmp_path / "b.npz")
    a = load_npz(tmp_path / "a.npz", clip.joint_names, clip.body_names)
    b = load_npz(tmp_path / "b.npz", clip.joint_names, clip.body_names)
    assert_clips_equal(a, b)
    assert_clips_equal(a, clip)


def test_subset_selection_by_name(tmp_path):
    clip = random_clip()
    save_npz(clip, tmp_path / "a.npz")
    sub = load_npz(tmp_path / "a.npz", joint_names=["joint_3", "joint_1"], body_names=["body_2"])
    np.testing.assert_array_equal(sub.joint_pos, clip.joint_pos[:, [3, 1]])
    np.testing.assert_array_equal(sub.body_quat_w, clip.body_quat_w[:, [2]])
    assert sub.joint_names == ["joint_3", "joint_1"] and sub.body_names == ["body_2"]


def test_missing_requested_name_fails_naming_it(tmp_path):
    path = save_npz(random_clip(), tmp_path / "a.npz")
    with pytest.raises(MotionFormatError, match=r"a\.npz.*body_names.*'left_foot'"):
        load_npz(path, body_names=["body_0", "left_foot"])
    with pytest.raises(MotionFormatError, match=r"a\.npz.*joint_names.*'knee'"):
        load_npz(path, joint_names=["knee"])


def test_file_without_names(tmp_path):
    clip = random_clip()
    # a bare BeyondMimic file: no names, fps an integer array
    path = write_arrays(tmp_path / "bare.npz", clip, joint_names=None, body_names=None, fps=np.array([50]))
    with pytest.warns(UserWarning, match="no joint_names stored"):
        loaded = load_npz(path, joint_names=clip.joint_names)
    assert loaded.joint_names == clip.joint_names and loaded.body_names == []
    np.testing.assert_array_equal(loaded.joint_pos, clip.joint_pos)
    with pytest.raises(MotionFormatError, match=r"bare\.npz.*body_names.*3 entries, expected 2"):
        load_npz(path, body_names=["body_0", "body_1"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_npz(path)  # nothing requested: nothing to trust, no warning


@pytest.mark.parametrize(
    "override, message",
    [
        ({"body_quat_w": None}, r"missing field\(s\) body_quat_w"),
        ({"joint_vel": np.zeros((7, 5), np.float32)}, r"joint_vel: expected shape \[7, 4\].*found \[7, 5\]"),
        ({"body_lin_vel_w": np.zeros((6, 3, 3), np.float32)}, r"body_lin_vel_w: expected shape \[7, 3, 3\]"),
        ({"body_pos_w": np.zeros((7, 3), np.float32)}, r"body_pos_w: expected shape \[7, B, 3\]"),
        ({"fps": np.array([0.0])}, r"fps: expected a finite value > 0, found 0.0"),
        ({"fps": np.array([30.0, 50.0])}, r"fps: expected one number"),
        ({"joint_pos": np.zeros((7, 4), np.int64)}, r"joint_pos: expected a floating dtype, found int64"),
        ({"body_quat_w": np.ones((7, 3, 4), np.float32)}, r"body_quat_w: expected unit quaternions.*found \|q\| = 2"),
        ({"joint_names": np.array(["a", "b", "a", "c"])}, r"joint_names: expected unique names, found duplicates \['a'\]"),
        ({"body_names": np.array(["x", "y"])}, r"body_names: expected 3 names .*found 2"),
    ],
)
def test_bad_npz_fails_naming_file_and_field(tmp_path, override, message):
    path = write_arrays(tmp_path / "bad.npz", random_clip(), **override)
    with pytest.raises(MotionFormatError, match=r"bad\.npz: .*" + message):
        load_npz(path)


def test_nan_fails_naming_frame(tmp_path):
    clip = random_clip()
    clip.body_ang_vel_w[4, 1, 2] = np.nan
    path = write_arrays(tmp_path / "nan.npz", clip)
    message = r"nan\.npz: field body_ang_vel_w: expected finite values, found non-finite at frame 4"
    with pytest.raises(MotionFormatError, match=message):
        load_npz(path)
    with pytest.raises(MotionFormatError, match=r"out\.npz: field body_ang_vel_w"):
        save_npz(clip, tmp_path / "out.npz")  # an invalid clip is never written
    assert not (tmp_path / "out.npz").exists()


def test_unreadable_and_missing_files(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(MotionFormatError, match=r"junk\.npz: not a readable NPZ"):
        load_npz(tmp_path / "junk.npz")
    with pytest.raises(MotionFormatError, match=r"nope\.npz: motion file not found"):
        load_npz(tmp_path / "nope.npz")


def csv_row(root=(0.0, 0.0, 0.8), quat_xyzw=(0.0, 0.0, 0.0, 1.0), joints=None) -> str:
    joints = np.zeros(29) if joints is None else joints
    return ",".join(f"{v:.6f}" for v in (*root, *quat_xyzw, *joints))


def test_csv_reads_and_converts_quaternion_to_wxyz(tmp_path):
    s = np.sqrt(0.5)
    joints = np.arange(29) * 0.01
    path = tmp_path / "clip.csv"
    path.write_text(csv_row() + "\n" + csv_row((1.0, 2.0, 0.7), (0.0, 0.0, s, s), joints) + "\n\n")
    root_pos, root_quat, joint_pos = load_csv(path)
    assert root_pos.shape == (2, 3) and root_quat.shape == (2, 4) and joint_pos.shape == (2, 29)
    np.testing.assert_allclose(root_quat, [[1, 0, 0, 0], [s, 0, 0, s]], atol=1e-6)  # wxyz
    np.testing.assert_allclose(root_pos[1], [1.0, 2.0, 0.7])
    np.testing.assert_allclose(joint_pos[1], joints, atol=1e-6)


@pytest.mark.parametrize(
    "second_line, message",
    [
        (csv_row() + ",0.1", r"bad\.csv:2: expected 36 columns .*found 37"),
        (",".join(["0"] * 35), r"bad\.csv:2: expected 36 columns .*found 35"),
        (csv_row().replace("0.800000", "nan"), r"bad\.csv:2: expected finite values, found nan in column 3"),
        (csv_row().replace("0.800000", "abc"), r"bad\.csv:2: not a number"),
        (csv_row(quat_xyzw=(0, 0, 0, 0)), r"bad\.csv:2: expected a unit root quaternion"),
    ],
)
def test_bad_csv_fails_naming_file_and_line(tmp_path, second_line, message):
    path = tmp_path / "bad.csv"
    path.write_text(csv_row() + "\n" + second_line + "\n")
    with pytest.raises(MotionFormatError, match=message):
        load_csv(path)


@pytest.mark.skipif(not REAL_CSV.is_file(), reason="shared LAFAN1 clip not present")
def test_real_csv_loads():
    root_pos, root_quat, joint_pos = load_csv(REAL_CSV)
    assert root_pos.shape == (3945, 3) and joint_pos.shape == (3945, 29)
    np.testing.assert_allclose(np.linalg.norm(root_quat, axis=1), 1.0, atol=1e-12)
    # first row: x y z w = 0.003238 0.023534 -0.070976 0.997195, so w leads after conversion
    first = np.array([0.997195, 0.003238, 0.023534, -0.070976])
    np.testing.assert_allclose(root_quat[0], first / np.linalg.norm(first), atol=1e-12)
    assert 0.6 < root_pos[:, 2].mean() < 0.85  # a standing pelvis height, metres


def test_cli_info_and_bad_file(tmp_path, capsys):
    path = save_npz(random_clip(), tmp_path / "clip.npz")
    assert motion_cli(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "fps:      50" in out and "frames:   7" in out and "duration: 0.120 s" in out and "body_2" in out
    (tmp_path / "bad.npz").write_bytes(b"junk")
    assert motion_cli(["info", str(tmp_path / "bad.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.npz: not a readable NPZ" in err and "Traceback" not in err


def test_cli_synth_writes_a_valid_clip(tmp_path, capsys):
    out = tmp_path / "walk.npz"
    assert motion_cli(["synth", "walk", "-o", str(out), "--duration", "3.5"]) == 0
    assert "176 frames at 50 fps" in capsys.readouterr().out
    clip = load_npz(out)
    assert clip.num_frames == 176 and len(clip.joint_names) == 29 and "pelvis" in clip.body_names


def test_cli_render_passes_paths(tmp_path, monkeypatch, capsys):
    calls = []
    fake = types.ModuleType("locomimic.motions.render")
    fake.render_clip = lambda clip_path, out_path: calls.append((Path(clip_path), Path(out_path)))
    fake.output_is_folder = lambda out_path: False  # the command checks the output before rendering
    monkeypatch.setitem(sys.modules, "locomimic.motions.render", fake)
    assert motion_cli(["render", str(tmp_path / "clip.npz")]) == 0
    assert motion_cli(["render", str(tmp_path / "clip.npz"), "-o", str(tmp_path / "v.mp4")]) == 0
    assert calls == [(tmp_path / "clip.npz", tmp_path / "clip.mp4"), (tmp_path / "clip.npz", tmp_path / "v.mp4")]
    assert capsys.readouterr().out.splitlines() == [f"wrote {tmp_path / 'clip.mp4'}", f"wrote {tmp_path / 'v.mp4'}"]
