"""Reliability probes of motion files and ``locomimic-motion``: each bad input is refused in one line naming the
file, field and expected value (status 2, no traceback), before any work where it can be, leaving no output;
the inputs that already behaved are kept here too so they stay that way.

The clips are rewritten from the embedded synthesized walk; no third-party data.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest

from locomimic.cli.motion import main as motion_cli
from locomimic.motions import MotionFormatError, load_npz
from locomimic.motions.formats import ARRAY_FIELDS
from locomimic.motions.synth import default_walk_clip_path
from locomimic.utils.config import ConfigError
from locomimic.robots.unitree_g1 import JOINT_NAMES

STAND = "0,0,0.79,0,0,0,1," + ",".join(["0"] * 29)
"""A CSV row: the pelvis 0.79 m up, upright (quaternion x y z w), every joint at 0."""


def one_line(err: str) -> str:
    """The single error line of a refused command (no traceback, nothing else on stderr)."""
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def write(path: Path, arrays: dict[str, np.ndarray], **overrides) -> Path:
    out = dict(arrays)
    out.update(overrides)
    np.savez(path, **out)
    return path


@pytest.fixture(scope="module")
def walk() -> dict[str, np.ndarray]:
    """The walk's arrays and names (10 s at 50 fps)."""
    clip = load_npz(default_walk_clip_path())
    arrays = {k: getattr(clip, k) for k in ARRAY_FIELDS}
    arrays.update(fps=np.array([clip.fps]), joint_names=np.array(clip.joint_names),
                  body_names=np.array(clip.body_names))
    return arrays


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


# ---------------------------------------------------------------------- NPZ files
def test_a_truncated_npz_is_one_line_naming_the_file(tmp_path, walk, capsys):
    good = write(tmp_path / "good.npz", walk)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    assert motion_cli(["info", str(cut)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-motion info: error: {cut}: not a readable NPZ file "
                                                 f"(File is not a zip file)")


@pytest.mark.parametrize("content", [  # np.load would return a .npy's array, and try to unpickle other bytes
    _npy(np.zeros(3)),
    bytes(range(256)) * 4,
], ids=["npy", "other_bytes"])
def test_a_file_that_is_no_npz_is_one_line(tmp_path, capsys, content):
    path = tmp_path / "clip.npz"
    path.write_bytes(content)
    assert motion_cli(["info", str(path)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-motion info: error: {path}: not a readable NPZ file "
                                                 f"(expected a zip archive of .npy arrays)")


def test_knees_swapped_for_3_s_of_a_30_s_clip_fail_the_kinematic_check(tmp_path, walk, capsys):
    # 5 evenly spread frames (0, 7.5, 15, 22.5, 30 s) miss a 3 s window: every frame is checked
    long = {k: np.concatenate([walk[k]] * 3) for k in ARRAY_FIELDS}
    left, right = JOINT_NAMES.index("left_knee_joint"), JOINT_NAMES.index("right_knee_joint")
    window = slice(50, 200)  # 1 s to 4 s: walking, the knees bent differently
    for k in ("joint_pos", "joint_vel"):
        long[k][window, [left, right]] = long[k][window, [right, left]]
    path = write(tmp_path / "swapped.npz", walk, **long)
    with pytest.raises(MotionFormatError) as e:
        load_npz(path)
    m = re.fullmatch(rf"{path}: forward kinematics of the stored root and joints does not reproduce the stored "
                     r"bodies: body '(\w+)' is (\d\.\d+) m from where the file has it \(frame (\d+)\), .*",
                     str(e.value))
    assert m and "ankle" in m.group(1) and 50 <= int(m.group(3)) < 200, str(e.value)
    assert motion_cli(["info", str(path)]) == 2
    assert one_line(capsys.readouterr().err) == f"locomimic-motion info: error: {e.value}"


def test_the_whole_walk_passes_the_every_frame_check(walk):
    check = load_npz(default_walk_clip_path()).layout.check
    assert check.passed and check.num_frames == len(walk["joint_pos"]) == 501 and check.pos_error < 1e-4


# ---------------------------------------------------------------------- CSV files
def test_a_csv_root_quaternion_scaled_by_2_is_refused_naming_the_line(tmp_path, capsys):
    csv, out = tmp_path / "clip.csv", tmp_path / "clip.npz"
    rows = [STAND] * 10
    rows[4] = STAND.replace("0,0,0,1,", "0,0,0,2,", 1)
    csv.write_text("\n".join(rows) + "\n")
    assert motion_cli(["convert", str(csv), "-o", str(out)]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"locomimic-motion convert: error: {csv}:5: expected a unit root quaternion (columns 4-7, |q| within "
        f"0.001 of 1), found |q| = 2"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.csv"]


def test_a_csv_that_is_not_text_is_one_line_naming_it(tmp_path, capsys):
    csv = tmp_path / "clip.csv"
    csv.write_bytes(STAND.encode() + b"\n\xff\xfe\x00\n")
    assert motion_cli(["convert", str(csv)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-motion convert: error: {csv}: expected a UTF-8 text "
                                                 f"CSV, found bytes that are not (invalid start byte at byte "
                                                 f"{len(STAND) + 1})")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.csv"]


def test_a_near_unit_csv_quaternion_is_normalised(tmp_path, capsys):
    csv, out = tmp_path / "clip.csv", tmp_path / "clip.npz"
    rows = [STAND] * 10
    rows[4] = STAND.replace("0,0,0,1,", "0,0,0,1.0005,", 1)  # six printed digits: a rounding, not a wrong file
    csv.write_text("\n".join(rows) + "\n")
    assert motion_cli(["convert", str(csv), "-o", str(out), "--output-fps", "30"]) == 0
    np.testing.assert_allclose(np.linalg.norm(load_npz(out).body_quat_w[4], axis=-1), 1.0, atol=1e-6)


# ---------------------------------------------------------------------- output paths, checked before the work
def _work_started(*args, **kwargs):
    raise AssertionError("the work started before the output path was checked")


@pytest.mark.parametrize("command, module, function", [
    (["convert", "{csv}"], "locomimic.motions.convert", "convert_csv"),
    (["synth", "walk"], "locomimic.motions.synth", "synthesize_walk_clip"),
    (["retarget", "{csv}"], "locomimic.motions.retarget", "retarget_file"),
    (["render", "{npz}"], "locomimic.motions.render", "render_clip"),
])
def test_an_unwritable_output_is_refused_before_the_work(tmp_path, monkeypatch, capsys, command, module, function):
    import importlib

    monkeypatch.setattr(importlib.import_module(module), function, _work_started)
    csv, npz = tmp_path / "clip.csv", tmp_path / "clip.npz"
    csv.write_text(STAND + "\n")
    taken = tmp_path / "taken"
    taken.write_text("a file, not a folder")
    argv = [a.format(csv=csv, npz=npz) for a in command]
    out = taken / "out.npz"
    assert motion_cli([*argv, "-o", str(out)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-motion {argv[0]}: error: --output='{out}': '{taken}' "
                                                 f"is a file, expected a folder")
    folder = tmp_path / "a_folder"
    folder.mkdir()
    if argv[0] != "render":  # render writes PNG frames into a folder
        assert motion_cli([*argv, "-o", str(folder)]) == 2
        assert one_line(capsys.readouterr().err) == (f"locomimic-motion {argv[0]}: error: --output='{folder}': "
                                                     f"'{folder}' is a folder, expected a file")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a_folder", "clip.csv", "taken"]


def test_an_unusable_fetch_cache_is_refused_before_the_download(tmp_path, monkeypatch, capsys):
    import locomimic.motions.fetch

    monkeypatch.setattr(locomimic.motions.fetch, "fetch_lafan1", _work_started)
    taken = tmp_path / "taken"
    taken.write_text("")
    assert motion_cli(["fetch", "lafan1", "dance1_subject2", "--cache", str(taken)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-motion fetch: error: --cache='{taken}': '{taken}' is a "
                                                 f"file, expected a folder")


@pytest.mark.parametrize("argv", [
    ["convert", "clip.csv", "--input-fps", "inf"],
    ["convert", "clip.csv", "--output-fps", "nan"],
    ["synth", "walk", "--duration", "inf"],
])
def test_a_rate_or_duration_that_is_not_finite_is_refused(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        motion_cli(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and "Traceback" not in err
    assert re.search(rf"error: argument {argv[-2]}: expected a finite number > 0, found {argv[-1]}$", err.strip())
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_video_that_fails_half_way_leaves_nothing(tmp_path, monkeypatch):
    from locomimic.motions import render
    from locomimic.utils.gl import gl_backend

    try:
        gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))

    class HalfWritten:  # the encoder writes a little, then the disk is full
        def __init__(self, path, **kwargs):
            self.path = Path(path)

        def append_data(self, frame):
            self.path.write_bytes(b"\x00" * 100)
            raise OSError("disk full")

        def close(self):
            pass

    monkeypatch.setattr("imageio.v2.get_writer", HalfWritten)
    out = tmp_path / "walk.mp4"
    with pytest.raises(ConfigError, match=r"cannot write .*walk\.mp4: disk full"):  # one line, nothing left
        render.render_clip(default_walk_clip_path(), out, width=64, height=48, frames=[0, 1])
    assert list(tmp_path.iterdir()) == []
