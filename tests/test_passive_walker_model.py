"""The passive-walker model: DoF, slope gravity, masses, contacts, sign conventions, obs layout."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from locomimic.robots.passive_walker import (
    ACTION_JOINT_NAMES,
    FOOT_RADIUS,
    FOOT_SITE_NAMES,
    HIP,
    JOINT_NAMES,
    OBS_NAMES,
    SLOPE_RAD,
    TORSO_PITCH,
    WALKER_ENTITY_CFG,
    WALKER_GRAVITY,
    WALKER_TIMESTEP,
    leg_pitch,
    slope_gravity,
    walker_observation,
    walker_scene_spec,
    walker_spec,
)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return walker_scene_spec().compile()


def test_dof_joints_and_actuators(model):
    assert (model.nq, model.nv, model.nu) == (7, 7, 3)
    assert tuple(model.joint(i).name for i in range(model.njnt)) == JOINT_NAMES
    assert sorted(model.actuator(i).name for i in range(model.nu)) == sorted(ACTION_JOINT_NAMES)
    assert model.joint("left_hip_lock").range.tolist() == pytest.approx([0.0, 0.01])
    for knee in ("left_knee", "right_knee"):
        assert model.joint(knee).range.tolist() == pytest.approx([-0.3, 0.3])
    assert model.opt.timestep == WALKER_TIMESTEP


def test_gravity_is_rotated_by_the_slope(model):
    g = np.asarray(model.opt.gravity)
    assert np.linalg.norm(g) == pytest.approx(9.81)
    assert g[1] == 0.0 and g[0] > 0.0  # downhill is +x
    assert math.atan2(g[0], -g[2]) == pytest.approx(SLOPE_RAD)
    assert slope_gravity(0.0) == pytest.approx((0.0, 0.0, -9.81))
    # the MJCF's own option line mirrors the constants, so the file alone behaves the same
    bare = walker_spec().compile()
    assert np.asarray(bare.opt.gravity) == pytest.approx(WALKER_GRAVITY, abs=1e-5)
    assert bare.opt.timestep == WALKER_TIMESTEP


def test_masses(model):
    mass = {model.body(i).name: float(model.body_mass[i]) for i in range(1, model.nbody)}
    assert mass["torso"] == pytest.approx(5.0)
    assert mass["left_leg"] == pytest.approx(1.0) and mass["right_leg"] == pytest.approx(1.0)
    # shin 0.05 + foot sphere 0.1
    assert mass["left_foot"] == pytest.approx(0.15) and mass["right_foot"] == pytest.approx(0.15)
    assert sum(mass.values()) == pytest.approx(7.3)


def test_feet_touch_the_floor_at_start_and_only_feet_collide(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.xpos[model.body("torso").id, 2] == pytest.approx(1.3)
    for site in FOOT_SITE_NAMES:
        assert abs(data.site_xpos[model.site(site).id, 2] - FOOT_RADIUS) < 0.01
    bits = model.geom_contype | model.geom_conaffinity
    colliding = {model.geom(g).name for g in range(model.ngeom) if bits[g]}
    assert colliding == {"left_foot", "right_foot", "floor"}


def test_robot_spec_has_no_floor_and_no_actuators():
    bare = walker_spec().compile()
    assert bare.nu == 0
    assert mujoco.mjtGeom.mjGEOM_PLANE not in set(bare.geom_type.tolist())


def test_leg_pitch_sign_matches_the_kinematics(model):
    """Positive leg pitch means the foot is ahead (+x) of the hip; hip = right pitch - left pitch."""
    data = mujoco.MjData(model)
    qpos = np.zeros(7)
    qpos[TORSO_PITCH], qpos[HIP] = 0.2, 0.5  # torso leans forward, right leg swung ahead
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    hip_x = data.xpos[model.body("torso").id, 0]
    foot_dx = [data.site_xpos[model.site(s).id, 0] - hip_x for s in FOOT_SITE_NAMES]
    pitch = leg_pitch(torch.tensor(qpos, dtype=torch.float64)[None])[0]
    assert pitch.tolist() == pytest.approx([-0.2, 0.3])
    for dx, p in zip(foot_dx, pitch.tolist()):
        assert dx == pytest.approx(1.25 * math.sin(p), abs=1e-6)  # hip-to-foot-centre length 1.25 m


def test_observation_layout():
    joint_pos = torch.arange(7.0)[None]  # value = joint index
    joint_vel = 10.0 + torch.arange(7.0)[None]  # value = 10 + joint index
    obs = walker_observation(joint_pos, joint_vel)[0].tolist()
    assert len(obs) == len(OBS_NAMES) == 11
    for name, value in zip(OBS_NAMES, obs):
        joint = name.removesuffix("_vel")
        expected = JOINT_NAMES.index(joint) + (10.0 if name.endswith("_vel") else 0.0)
        assert value == expected, name


def test_entity_cfg_builds_in_a_scene():
    from locomimic.scene import Scene, SceneCfg

    scene = Scene(SceneCfg(entities={"robot": WALKER_ENTITY_CFG}))
    robot = scene["robot"]
    assert tuple(robot.joint_names) == JOINT_NAMES
    assert sorted(robot.actuator_names) == sorted(ACTION_JOINT_NAMES)
    assert robot.default_joint_vel_list[JOINT_NAMES.index("slide_x")] > 0.0  # launched downhill
