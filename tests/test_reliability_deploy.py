"""Reliability probes of ``locomimic-deploy sim2sim``: a bad ``--motion``, ``--seconds``, ``--output`` or ``--video``
is refused in one line naming the file, field and expected value (status 2, no traceback), before the episode
(and, where the check is cheap, before mujoco / onnxruntime are imported), leaving no output behind. A motion
file is refused by deployment with the very line training refuses it with. The inputs that already behaved
are kept here too. The policies are untrained exports; the clips are rewritten from the embedded walk.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

import locomimic
from locomimic.cli.deploy import main
from locomimic.deploy import Sim2Sim
from locomimic.export import export_policy
from locomimic.motions import MotionFormatError, load_npz
from locomimic.motions.formats import ARRAY_FIELDS
from locomimic.motions.synth import default_walk_clip_path
from locomimic.robots.unitree_g1 import BODY_NAMES, JOINT_NAMES
from locomimic.tasks.tracking.mdp import TRACKED_BODY_NAMES
from locomimic.tasks.tracking.tracking_env_cfg import TrackingEnvCfg

MOTION_BODIES = list(dict.fromkeys((BODY_NAMES[0], "torso_link", *TRACKED_BODY_NAMES)))
"""The bodies the tracking task reads of a clip (root, anchor, tracked), as its motion command selects them."""


def one_line(err: str) -> str:
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def _export(env, path: Path) -> Path:
    obs = env.reset()[0]["policy"]
    torch.manual_seed(0)
    export_policy(nn.Sequential(nn.Linear(obs.shape[-1], env.num_actions)), obs.shape[-1], path, env=env)
    return path


@pytest.fixture(scope="module")
def g1(tmp_path_factory) -> Path:
    """A G1 tracking policy without a baked-in clip (it needs ``--motion``)."""
    cfg = TrackingEnvCfg()
    cfg.scene.num_envs = 1
    return _export(locomimic.make("Tracking-Flat-G1", cfg=cfg), tmp_path_factory.mktemp("g1") / "g1.onnx")


@pytest.fixture(scope="module")
def cartpole(tmp_path_factory) -> Path:
    """A policy that tracks no motion."""
    env = locomimic.make("Cartpole", num_envs=1, device="cpu")
    return _export(env, tmp_path_factory.mktemp("cartpole") / "cartpole.onnx")


@pytest.fixture(scope="module")
def walk() -> dict[str, np.ndarray]:
    clip = load_npz(default_walk_clip_path())
    arrays = {k: getattr(clip, k)[:100] for k in ARRAY_FIELDS}
    arrays.update(fps=np.array([clip.fps]), joint_names=np.array(clip.joint_names),
                  body_names=np.array(clip.body_names))
    return arrays


def write(path: Path, arrays: dict[str, np.ndarray], **overrides) -> Path:
    out = dict(arrays)
    for k, v in overrides.items():
        if v is None:
            out.pop(k)
        else:
            out[k] = v
    np.savez(path, **out)
    return path


def _truncated(path: Path, walk) -> Path:
    whole = write(path, walk).read_bytes()
    path.write_bytes(whole[: len(whole) // 2])
    return path


def _nan(path: Path, walk) -> Path:
    joint_pos = walk["joint_pos"].copy()
    joint_pos[7, 3] = np.nan
    return write(path, walk, joint_pos=joint_pos)


def _scaled_quaternion(path: Path, walk) -> Path:
    quat = walk["body_quat_w"].copy()
    quat[12, 4] *= 1.5
    return write(path, walk, body_quat_w=quat)


def _permuted_joints(path: Path, walk) -> Path:
    names = walk["joint_names"].copy()
    knee, hip = JOINT_NAMES.index("left_knee_joint"), JOINT_NAMES.index("left_hip_pitch_joint")
    names[[knee, hip]] = names[[hip, knee]]  # the names swapped, the columns not
    return write(path, walk, joint_names=names)


def _lacking_a_field(path: Path, walk) -> Path:
    return write(path, walk, body_lin_vel_w=None)


def _missing(path: Path, walk) -> Path:
    return path


def _work_started(*args, **kwargs):
    raise AssertionError("the episode started before the bad input was refused")


# ---------------------------------------------------------------------- --motion
@pytest.mark.parametrize("make_file", [_truncated, _nan, _scaled_quaternion, _permuted_joints, _lacking_a_field,
                                       _missing])
def test_a_bad_motion_is_refused_with_training_s_line(g1, walk, tmp_path, capsys, make_file):
    clip = make_file(tmp_path / f"{make_file.__name__[1:]}.npz", walk)
    with pytest.raises(MotionFormatError) as training:  # what the tracking task's motion command raises
        load_npz(clip, joint_names=JOINT_NAMES, body_names=MOTION_BODIES)
    assert main(["sim2sim", str(g1), "--motion", str(clip), "--seconds", "0.1"]) == 2
    err = one_line(capsys.readouterr().err)
    if make_file is _permuted_joints:  # checked on the policy's own MJCF: the same bodies, its own rounding
        numbers = lambda text: re.sub(r"\d+\.\d+|frame \d+", "#", text)  # noqa: E731
        assert numbers(err) == numbers(f"locomimic-deploy: error: {training.value}")
        assert f"{clip}: forward kinematics of the stored root and joints does not reproduce" in err
    else:
        assert err == f"locomimic-deploy: error: {training.value}"


def test_a_good_motion_runs_and_is_reported(g1, walk, tmp_path, capsys):
    clip = write(tmp_path / "walk.npz", walk)
    out = tmp_path / "report.json"
    assert main(["sim2sim", str(g1), "--motion", str(clip), "--seconds", "0.2", "--output", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["motion"] == str(clip) and report["episode_steps"] >= 1 and "error_joint_pos" in report["tracking"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json", "walk.npz"]  # no temporary file left
    assert f"wrote {out}" in capsys.readouterr().out


def test_reading_a_motion_imports_neither_torch_nor_the_training_side(g1, walk, tmp_path):
    clip = write(tmp_path / "walk.npz", walk)
    code = (
        "import sys; from locomimic.cli.deploy import main; "
        f"assert main(['sim2sim', {str(g1)!r}, '--motion', {str(clip)!r}, '--seconds', '0.1']) == 0; "
        "heavy = [m for m in ('torch', 'warp', 'locomimic.motions', 'locomimic.robots') if m in sys.modules]; "
        "assert not heavy, heavy"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr


def test_a_motion_for_a_policy_that_tracks_none_is_refused(cartpole, walk, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(Sim2Sim, "run", _work_started)
    clip = write(tmp_path / "walk.npz", walk)
    assert main(["sim2sim", str(cartpole), "--motion", str(clip)]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"locomimic-deploy: error: --motion {clip}: {cartpole} tracks no motion (its metadata has no "
        f"'anchor_body_name'); run it without --motion"
    )


# ---------------------------------------------------------------------- --mjcf
def test_a_missing_or_malformed_mjcf_is_one_line(cartpole, tmp_path, capsys):
    missing = tmp_path / "robot.xml"
    assert main(["sim2sim", str(cartpole), "--mjcf", str(missing)]) == 2
    assert one_line(capsys.readouterr().err) == f"locomimic-deploy: error: --mjcf {missing}: no such file"
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body")
    assert main(["sim2sim", str(cartpole), "--mjcf", str(broken)]) == 2
    assert one_line(capsys.readouterr().err).startswith(f"locomimic-deploy: error: --mjcf {broken}: not a loadable "
                                                        f"MJCF (XML parse error")
    no_mesh = tmp_path / "no_mesh.xml"
    no_mesh.write_text('<mujoco><asset><mesh name="m" file="absent.stl"/></asset><worldbody><body><joint '
                       'name="slider" type="slide"/><geom type="mesh" mesh="m"/></body></worldbody></mujoco>')
    assert main(["sim2sim", str(cartpole), "--mjcf", str(no_mesh)]) == 2
    assert one_line(capsys.readouterr().err).startswith(f"locomimic-deploy: error: --mjcf {no_mesh}: not a loadable "
                                                        f"MJCF (")


# ---------------------------------------------------------------------- --seconds
def test_a_duration_that_is_not_positive_and_finite_is_refused_before_the_heavy_imports(cartpole):
    code = (
        "import sys\n"
        "from locomimic.cli.deploy import main\n"
        "for value in ('nan', 'inf', '-inf', '0', '-1'):\n"
        f"    assert main(['sim2sim', {str(cartpole)!r}, '--seconds=' + value]) == 2\n"
        "heavy = [m for m in ('mujoco', 'onnxruntime', 'torch', 'numpy') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert "Traceback" not in result.stderr and len(lines) == 5, result.stderr
    for value, line in zip(("nan", "inf", "-inf", "0", "-1"), lines):
        assert line == f"locomimic-deploy: error: --seconds {value}: expected a positive, finite duration [s]"


def test_a_duration_shorter_than_one_control_step_is_refused(cartpole, monkeypatch, capsys):
    monkeypatch.setattr(Sim2Sim, "start", _work_started)
    assert main(["sim2sim", str(cartpole), "--seconds", "0.001"]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-deploy: error: --seconds 0.001: expected at least one "
                                                 f"control step of {cartpole} (0.02 s)")


def test_one_control_step_runs_one_step(cartpole, capsys):
    assert main(["sim2sim", str(cartpole), "--seconds", "0.02"]) == 0
    assert "(1 steps)" in capsys.readouterr().out


# ---------------------------------------------------------------------- --output and --video
@pytest.mark.parametrize("flag, name", [("--output", "report.json"), ("--video", "episode.mp4")])
def test_an_unwritable_output_is_refused_before_the_episode(cartpole, tmp_path, monkeypatch, capsys, flag, name):
    monkeypatch.setattr(Sim2Sim, "__init__", _work_started)
    taken = tmp_path / "taken"
    taken.write_text("a file, not a folder")
    under_a_file = taken / name
    assert main(["sim2sim", str(cartpole), "--seconds", "0.1", flag, str(under_a_file)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-deploy: error: {flag}='{under_a_file}': '{taken}' is a "
                                                 f"file, expected a folder")
    folder = tmp_path / name
    folder.mkdir()
    assert main(["sim2sim", str(cartpole), "--seconds", "0.1", flag, str(folder)]) == 2
    assert one_line(capsys.readouterr().err) == (f"locomimic-deploy: error: {flag}='{folder}': '{folder}' is a "
                                                 f"folder, expected a file")
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(["taken", name])


def test_a_video_that_is_not_mp4_is_refused_before_the_episode(cartpole, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(Sim2Sim, "__init__", _work_started)
    gif = tmp_path / "episode.gif"
    assert main(["sim2sim", str(cartpole), "--video", str(gif)]) == 2
    assert one_line(capsys.readouterr().err) == f"locomimic-deploy: error: --video='{gif}': expected a .mp4 file"


def test_an_interrupted_episode_leaves_no_video_and_no_report(cartpole, tmp_path, monkeypatch):
    from locomimic.utils.gl import gl_backend

    try:
        gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))
    act = Sim2Sim.act

    def interrupted(self, state, step):
        if step == 3:
            raise KeyboardInterrupt  # Ctrl-C half-way through the episode, the video half written
        return act(self, state, step)

    monkeypatch.setattr(Sim2Sim, "act", interrupted)
    video, out = tmp_path / "episode.mp4", tmp_path / "report.json"
    with pytest.raises(KeyboardInterrupt):
        main(["sim2sim", str(cartpole), "--seconds", "0.2", "--video", str(video), "--output", str(out)])
    assert list(tmp_path.iterdir()) == []
