"""A clip's forward kinematics (locomimic.deploy.kinematics) and the xyzw <-> wxyz order (locomimic.deploy.frames)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from locomimic.deploy.frames import wxyz_to_xyzw, xyzw_to_wxyz
from locomimic.deploy.kinematics import clip_forward_kinematics, posed_frames

ARM = """<mujoco><worldbody><body name="base"><freejoint/><geom size="0.1"/>
  <body name="link" pos="0.5 0 0"><joint name="hinge" axis="0 0 1"/><geom size="0.1"/></body>
</body></worldbody></mujoco>"""

C, S = math.cos(math.pi / 4), math.sin(math.pi / 4)  # half angles of a quarter turn


def test_xyzw_and_wxyz_convert_into_each_other():
    xyzw = np.array([[0.0, 0.0, S, C], [1.0, 0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(xyzw_to_wxyz(xyzw), [[C, 0.0, 0.0, S], [0.0, 1.0, 0.0, 0.0]])
    batch = np.random.default_rng(0).normal(size=(5, 3, 4))
    np.testing.assert_array_equal(wxyz_to_xyzw(xyzw_to_wxyz(batch)), batch)
    assert xyzw_to_wxyz(batch).shape == (5, 3, 4)
    assert not np.shares_memory(xyzw_to_wxyz(batch), batch)  # a copy: the caller's array is never reordered


def test_clip_forward_kinematics_poses_each_frame():
    model = mujoco.MjModel.from_xml_string(ARM)
    qpos = np.array([
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],  # at the origin, straight
        [1.0, 2.0, 3.0, C, 0.0, 0.0, S, 0.0],  # moved and turned a quarter about z
        [1.0, 2.0, 3.0, C, 0.0, 0.0, S, math.pi / 2],  # and the hinge a quarter more
    ])
    ids = [model.body("link").id, model.body("base").id]
    pos, quat = clip_forward_kinematics(model, qpos, ids)
    assert pos.shape == (3, 2, 3) and quat.shape == (3, 2, 4)
    np.testing.assert_allclose(pos[:, 0], [[0.5, 0.0, 0.0], [1.0, 2.5, 3.0], [1.0, 2.5, 3.0]], atol=1e-12)
    np.testing.assert_allclose(pos[:, 1], qpos[:, :3], atol=1e-12)
    np.testing.assert_allclose(quat[:, 1], qpos[:, 3:7], atol=1e-12)
    np.testing.assert_allclose(quat[2, 0], [0.0, 0.0, 0.0, 1.0], atol=1e-12)  # half a turn about z in all


def test_posed_frames_sets_qvel_and_reuses_one_data():
    model = mujoco.MjModel.from_xml_string(ARM)
    qpos = np.tile(model.qpos0, (4, 1))
    qpos[:, 7] = np.linspace(0.0, 1.0, 4)
    qvel = np.arange(4 * model.nv, dtype=float).reshape(4, model.nv)
    seen = []
    for t, data in enumerate(posed_frames(model, qpos, qvel)):
        np.testing.assert_array_equal(data.qvel, qvel[t])
        np.testing.assert_allclose(data.xquat[model.body("link").id], [np.cos(qpos[t, 7] / 2), 0, 0,
                                                                       np.sin(qpos[t, 7] / 2)], atol=1e-12)
        seen.append(data)
    assert len(seen) == 4 and all(d is seen[0] for d in seen)
