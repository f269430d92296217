"""The synthesized walk: planted stance feet, no floor penetration, plausible and repeatable."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from locomimic.motions.formats import load_npz
from locomimic.motions.synth import default_walk_clip_path, synthesize_walk, synthesize_walk_clip
from locomimic.robots.unitree_g1 import BODY_NAMES, FOOT_SITE_NAMES, JOINT_NAMES, default_qpos, g1_model, sole_heights

STANCE_HEIGHT = 0.01
"""A foot whose sole is lower than this [m] counts as standing on the floor."""


@pytest.fixture(scope="module")
def walk():
    return synthesize_walk()


@pytest.fixture(scope="module")
def feet(walk):
    """Foot site positions ``[T, 2, 3]`` and sole heights ``[T, 2]`` of the walk."""
    root_pos, root_quat, joint_pos, _ = walk
    model = g1_model(with_actuators=False)
    data = mujoco.MjData(model)
    sites = [model.site(n).id for n in FOOT_SITE_NAMES]
    pos, heights = [], []
    for qpos in np.concatenate([root_pos, root_quat, joint_pos], axis=1):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        pos.append(data.site_xpos[sites].copy())
        heights.append(sole_heights(model, data))
    return np.array(pos), np.array(heights)


def stance_phases(on_floor: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` frame ranges where ``on_floor`` is true."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on_floor.astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def test_shapes(walk):
    root_pos, root_quat, joint_pos, fps = walk
    assert fps == 50
    assert root_pos.shape == (501, 3) and root_quat.shape == (501, 4) and joint_pos.shape == (501, 29)
    np.testing.assert_allclose(np.linalg.norm(root_quat, axis=-1), 1.0, atol=1e-9)


def test_stance_feet_do_not_slip(feet):
    pos, heights = feet
    for foot in range(2):
        phases = stance_phases(heights[:, foot] < STANCE_HEIGHT)
        assert len(phases) >= 8, "each foot should step several times"
        for start, stop in phases:
            xy = pos[start:stop, foot, :2]
            slip = np.linalg.norm(xy - xy[0], axis=-1).max()
            assert slip < 0.02, f"{FOOT_SITE_NAMES[foot]} slides {slip:.3f} m in frames {start}-{stop}"


def test_feet_do_not_enter_the_floor_and_lift_in_swing(feet):
    _, heights = feet
    assert heights.min() > -0.01
    assert np.all((heights.max(0) > 0.05) & (heights.max(0) < 0.08))
    assert np.all(heights.min(1) < STANCE_HEIGHT), "a frame with both feet in the air is a jump, not a walk"


def test_is_deterministic_and_seeded(walk):
    again = synthesize_walk()
    for a, b in zip(walk, again):
        np.testing.assert_array_equal(a, b)
    other = synthesize_walk(seed=1)
    assert not np.allclose(walk[2], other[2])


def test_root_and_joints_are_plausible(walk):
    root_pos, _, joint_pos, fps = walk
    assert np.all((root_pos[:, 2] > 0.7) & (root_pos[:, 2] < 0.85))
    low, high = g1_model(with_actuators=False).jnt_range[1:].T
    assert np.all((joint_pos >= low) & (joint_pos <= high))
    # it walks forward at about the commanded speed over the walking part (8 s between the stands)
    assert root_pos[-1, 0] - root_pos[0, 0] == pytest.approx(0.5 * 8.0, rel=0.15)
    assert np.abs(root_pos[:, 1]).max() < 0.08
    # it starts in the default pose and ends close to it
    np.testing.assert_allclose(joint_pos[0], default_qpos()[7:], atol=1e-9)
    np.testing.assert_allclose(joint_pos[-1], default_qpos()[7:], atol=0.02)
    assert np.abs(np.diff(joint_pos, axis=0) * fps).max() < 10.0  # rad/s: smooth, no IK flips


def test_rejects_a_clip_too_short_to_walk():
    with pytest.raises(ValueError, match="duration"):
        synthesize_walk(duration_s=2.5)


def test_clip_and_cached_file(tmp_path, monkeypatch, walk):
    clip = synthesize_walk_clip()
    assert clip.joint_names == list(JOINT_NAMES) and clip.body_names == list(BODY_NAMES)
    np.testing.assert_allclose(clip.joint_pos, walk[2], atol=1e-6)
    np.testing.assert_allclose(clip.body_pos_w[:, 0], walk[0], atol=1e-6)

    monkeypatch.setenv("LOCOMIMIC_CACHE", str(tmp_path))
    path = default_walk_clip_path()
    assert path == tmp_path / "motions" / "walk_r2.npz" and path.is_file()
    stamp = path.stat().st_mtime_ns
    assert default_walk_clip_path() == path and path.stat().st_mtime_ns == stamp  # reused, not rebuilt
    np.testing.assert_allclose(load_npz(path).joint_pos, clip.joint_pos, atol=1e-6)
    path.unlink()
    assert default_walk_clip_path().is_file()  # regenerated when missing


def test_rejects_steps_longer_than_the_legs():
    with pytest.raises(RuntimeError, match="reach"):
        synthesize_walk(duration_s=4.0, speed=0.9)
