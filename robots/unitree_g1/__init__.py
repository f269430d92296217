"""Unitree G1 (29 DoF): the model file, joint and body names, default pose, motors and PD gains.

The PD gains follow one rule for every joint: a critically over-damped second-order response of
the reflected rotor inertia alone, ``kp = armature * w^2`` and ``kd = 2 * zeta * armature * w`` with
``w = 2 pi 10 Hz`` and ``zeta = 2``. Policies output ``action * ACTION_SCALE + DEFAULT_JOINT_POS``
as the position target, with ``ACTION_SCALE = 0.25 * effort_limit / kp``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from locomimic.scene.entity import ActuatorCfg, EntityCfg, InitialStateCfg, add_pd_actuators

G1_XML = Path(__file__).with_name("g1.xml")

JOINT_NAMES: tuple[str, ...] = (
    "left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint",
    "left_knee_joint", "left_ankle_pitch_joint", "left_ankle_roll_joint",
    "right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint",
    "right_knee_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint",
    "waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint", "left_shoulder_yaw_joint",
    "left_elbow_joint", "left_wrist_roll_joint", "left_wrist_pitch_joint", "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint",
    "right_elbow_joint", "right_wrist_roll_joint", "right_wrist_pitch_joint", "right_wrist_yaw_joint",
)
"""The 29 hinge joints in model order, which is also the actuator and action order."""

BODY_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip_pitch_link", "left_hip_roll_link", "left_hip_yaw_link",
    "left_knee_link", "left_ankle_pitch_link", "left_ankle_roll_link",
    "right_hip_pitch_link", "right_hip_roll_link", "right_hip_yaw_link",
    "right_knee_link", "right_ankle_pitch_link", "right_ankle_roll_link",
    "waist_yaw_link", "waist_roll_link", "torso_link",
    "left_shoulder_pitch_link", "left_shoulder_roll_link", "left_shoulder_yaw_link",
    "left_elbow_link", "left_wrist_roll_link", "left_wrist_pitch_link", "left_wrist_yaw_link",
    "right_shoulder_pitch_link", "right_shoulder_roll_link", "right_shoulder_yaw_link",
    "right_elbow_link", "right_wrist_roll_link", "right_wrist_pitch_link", "right_wrist_yaw_link",
)
"""All 30 bodies in model order (the world body excluded)."""

ROOT_BODY_NAME = "pelvis"
TORSO_BODY_NAME = "torso_link"
FOOT_BODY_NAMES = ("left_ankle_roll_link", "right_ankle_roll_link")
FOOT_SITE_NAMES = ("left_foot", "right_foot")
"""Sites 2 mm below the sole, under the ball of each foot."""
FOOT_GEOM_NAMES: tuple[tuple[str, ...], tuple[str, ...]] = (
    tuple(f"left_foot{i}_collision" for i in range(1, 8)),
    tuple(f"right_foot{i}_collision" for i in range(1, 8)),
)
"""The sole capsules of the left and the right foot."""
HAND_SITE_NAMES = ("left_palm", "right_palm")
IMU_SITE_NAMES = ("imu_in_pelvis", "imu_in_torso")

DEFAULT_ROOT_HEIGHT = 0.76
"""Pelvis height [m] at which the soles of the default pose touch flat ground (3 mm clearance)."""

DEFAULT_JOINT_POS: dict[str, float] = {name: 0.0 for name in JOINT_NAMES} | {
    "left_hip_pitch_joint": -0.312, "right_hip_pitch_joint": -0.312,
    "left_knee_joint": 0.669, "right_knee_joint": 0.669,
    "left_ankle_pitch_joint": -0.363, "right_ankle_pitch_joint": -0.363,
    "left_shoulder_pitch_joint": 0.2, "right_shoulder_pitch_joint": 0.2,
    "left_shoulder_roll_joint": 0.2, "right_shoulder_roll_joint": -0.2,
    "left_elbow_joint": 0.6, "right_elbow_joint": 0.6,
}
"""Standing pose with bent knees [rad], one exact joint name per key, in ``JOINT_NAMES`` order."""

SOFT_JOINT_POS_LIMIT_FACTOR = 0.9


@dataclass(frozen=True)
class Motor:
    """One kind of G1 joint drive, as seen at the joint (after the gearbox)."""

    name: str
    armature: float
    """Reflected rotor inertia [kg m^2]."""
    effort_limit: float
    """Peak joint torque [N m]."""
    velocity_limit: float
    """Peak joint speed [rad/s]."""


MOTOR_7520_14 = Motor("7520-14", armature=0.010177520, effort_limit=88.0, velocity_limit=32.0)
MOTOR_7520_22 = Motor("7520-22", armature=0.025101925, effort_limit=139.0, velocity_limit=20.0)
MOTOR_5020 = Motor("5020", armature=0.003609725, effort_limit=25.0, velocity_limit=37.0)
MOTOR_4010 = Motor("4010", armature=0.00425, effort_limit=5.0, velocity_limit=22.0)
# The ankles and the waist roll/pitch are each driven by two 5020s through a parallel linkage;
# seen at one joint that is twice the inertia and twice the torque of one motor.
MOTOR_2X5020 = Motor("2x5020", armature=2 * MOTOR_5020.armature, effort_limit=2 * MOTOR_5020.effort_limit,
                     velocity_limit=MOTOR_5020.velocity_limit)

MOTOR_GROUPS: tuple[tuple[Motor, tuple[str, ...]], ...] = (
    (MOTOR_7520_14, (r".*_hip_pitch_joint", r".*_hip_yaw_joint", r"waist_yaw_joint")),
    (MOTOR_7520_22, (r".*_hip_roll_joint", r".*_knee_joint")),
    (MOTOR_2X5020, (r".*_ankle_(pitch|roll)_joint", r"waist_(roll|pitch)_joint")),
    (MOTOR_5020, (r".*_shoulder_(pitch|roll|yaw)_joint", r".*_elbow_joint", r".*_wrist_roll_joint")),
    (MOTOR_4010, (r".*_wrist_(pitch|yaw)_joint",)),
)
"""Which motor drives which joints (regexes, full match); each joint is in exactly one group."""

NATURAL_FREQ = 2.0 * math.pi * 10.0
"""Closed-loop natural frequency w of the PD rule [rad/s]."""
DAMPING_RATIO = 2.0


def pd_gains(motor: Motor) -> tuple[float, float]:
    """``(kp, kd)`` of the PD rule for one motor."""
    kp = motor.armature * NATURAL_FREQ**2
    kd = 2.0 * DAMPING_RATIO * motor.armature * NATURAL_FREQ
    return kp, kd


def _motor_of(joint_name: str) -> Motor:
    hits = [m for m, exprs in MOTOR_GROUPS if any(re.fullmatch(e, joint_name) for e in exprs)]
    if len(hits) != 1:
        raise ValueError(f"unitree_g1: joint {joint_name!r} is in {len(hits)} motor groups, expected 1")
    return hits[0]


JOINT_MOTORS: dict[str, Motor] = {name: _motor_of(name) for name in JOINT_NAMES}

G1_ACTUATORS: tuple[ActuatorCfg, ...] = tuple(
    ActuatorCfg(
        joint_names_expr=exprs,
        stiffness=pd_gains(motor)[0],
        damping=pd_gains(motor)[1],
        effort_limit=motor.effort_limit,
        armature=motor.armature,
    )
    for motor, exprs in MOTOR_GROUPS
)

ACTION_SCALE: dict[str, float] = {
    name: 0.25 * motor.effort_limit / pd_gains(motor)[0] for name, motor in JOINT_MOTORS.items()
}
"""Per joint [rad per unit action], in ``JOINT_NAMES`` order."""


def g1_spec(with_actuators: bool = True) -> mujoco.MjSpec:
    """A fresh spec of the robot alone (no floor, no light), optionally with its PD actuators."""
    spec = mujoco.MjSpec.from_file(str(G1_XML))
    if with_actuators:
        add_pd_actuators(spec, G1_ACTUATORS, owner="unitree_g1")
    return spec


def g1_model(with_actuators: bool = True) -> mujoco.MjModel:
    """The compiled robot alone (no floor)."""
    return g1_spec(with_actuators).compile()


def g1_scene_spec(with_actuators: bool = True) -> mujoco.MjSpec:
    """The robot on a checkered floor with a light, for standalone simulation and rendering."""
    spec = g1_spec(with_actuators)
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=512, height=512, rgb1=[0.46, 0.50, 0.54], rgb2=[0.36, 0.40, 0.44],
    )
    floor_mat = spec.add_material(name="floor", texrepeat=[2.0, 2.0], texuniform=True)
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.add_texture(
        name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        width=256, height=256, rgb1=[0.62, 0.74, 0.86], rgb2=[0.2, 0.24, 0.3],
    )
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="floor",
        contype=1, conaffinity=1,
    )
    spec.worldbody.add_light(
        name="sun", pos=[0, 0, 4], dir=[0.3, 0.4, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.7, 0.7, 0.7], castshadow=True,
    )
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    return spec


def default_qpos() -> np.ndarray:
    """``[36]`` qpos of the default standing pose: pelvis at ``DEFAULT_ROOT_HEIGHT``, level, default joints."""
    root = (0.0, 0.0, DEFAULT_ROOT_HEIGHT, 1.0, 0.0, 0.0, 0.0)
    return np.array(root + tuple(DEFAULT_JOINT_POS[name] for name in JOINT_NAMES))


def sole_heights(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``[2]`` world z of the lowest point of the left and the right sole, from ``data``'s kinematics."""
    heights = []
    for names in FOOT_GEOM_NAMES:
        ids = [model.geom(n).id for n in names]
        axis_z = data.geom_xmat[ids].reshape(-1, 3, 3)[:, 2, 2]  # z component of each capsule's axis
        low = data.geom_xpos[ids, 2] - np.abs(axis_z) * model.geom_size[ids, 1] - model.geom_size[ids, 0]
        heights.append(low.min())
    return np.array(heights)


G1_ENTITY_CFG = EntityCfg(
    spec_fn=functools.partial(g1_spec, with_actuators=False),
    init_state=InitialStateCfg(pos=(0.0, 0.0, DEFAULT_ROOT_HEIGHT), joint_pos=dict(DEFAULT_JOINT_POS)),
    actuators=G1_ACTUATORS,
    soft_joint_pos_limit_factor=SOFT_JOINT_POS_LIMIT_FACTOR,
)
"""The G1 as a scene entity; the scene adds ``actuators`` to the bare spec."""


def g1_spec_with_sole_priority() -> mujoco.MjSpec:
    """The bare G1 whose soles take precedence in contacts (MuJoCo geom priority 1).

    Without it a contact's friction is the larger of the two geoms', so the terrain's 1.0 would hide
    every randomized sole friction below 1.0.
    """
    spec = g1_spec(with_actuators=False)
    for name in (n for side in FOOT_GEOM_NAMES for n in side):
        spec.geom(name).priority = 1
    return spec


G1_SOLE_PRIORITY_CFG = dataclasses.replace(G1_ENTITY_CFG, spec_fn=g1_spec_with_sole_priority)
"""The G1 entity whose soles set the contact's friction: the tracking and velocity tasks', whose events
randomize the sole friction (``SOLE_COLLISION_PATTERN``)."""
SOLE_COLLISION_PATTERN = r".*_foot\d_collision"
"""The sole capsules' geom names (``FOOT_GEOM_NAMES``) as a pattern, for the friction randomization."""
