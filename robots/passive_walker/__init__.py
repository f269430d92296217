"""Planar passive-dynamic biped (compass gait with telescopic legs) on a virtual 11.46 degree slope.

Model (``walker.xml``): a 5 kg torso sphere at the hip, two 1 kg thigh capsules, light shins and
0.1 kg foot spheres; the floor is the plane z = 0 and the slope is made by rotating gravity by
``SLOPE_RAD`` about y, so downhill is +x. The left leg is locked to the torso, so ``torso_pitch``
is the left leg's pitch; the right leg swings on ``hip``; both legs telescope on prismatic knees.

Joints, in MuJoCo tree order (the order of ``EntityData.joint_pos`` and of qpos / qvel)::

    0 slide_x        torso x [m]
    1 slide_z        torso z offset from its start height 1.3 m [m]
    2 torso_pitch    rotation about +y [rad]; positive tilts the torso forward (left foot backward)
    3 left_hip_lock  limited to 0-0.01 rad: the left leg is rigid to the torso
    4 left_knee      leg extension [m]; positive lengthens, negative retracts (range +-0.30)
    5 hip            right leg relative to the left [rad], axis -y: positive = right foot ahead
    6 right_knee     as left_knee

Sign convention used by the expert: a leg's pitch is positive when its foot is ahead (+x) of the
hip, so ``left pitch = left_hip_lock - torso_pitch`` and ``right pitch = hip - torso_pitch``, and
``hip = right pitch - left pitch``.

Actuation: PD position actuators on ``hip`` and both knees, added by
:func:`locomimic.scene.entity.add_pd_actuators` from ``WALKER_ACTUATORS`` (the XML has none).
Actions (expert targets, policy outputs) are ordered ``ACTION_JOINT_NAMES`` = (hip, left_knee,
right_knee); the framework adds actuators in joint order (left_knee, hip, right_knee), so map by
name. Targets are clipped to ``ACTION_LIMITS``.

Observation (11-D, ``OBS_NAMES``), following the write-up's list "x, z, torso pitch; x-dot, z-dot;
hip angle, left/right knee extensions; hip and knee joint velocities"::

    0 slide_x   1 slide_z   2 torso_pitch
    3 slide_x_vel   4 slide_z_vel
    5 hip   6 left_knee   7 right_knee
    8 hip_vel   9 left_knee_vel   10 right_knee_vel

(3 positions + 2 base velocities + 3 joint positions + 3 joint velocities = 11; the torso pitch rate
is the one state left out, as in the original layout. ``slide_x`` grows without bound along an
episode; a policy that should not depend on distance travelled can drop or zero it.)

The Scene's terrain is its own flat plane and it imposes the SimulationCfg's options on entities,
so a task must set ``gravity = WALKER_GRAVITY`` (or :func:`slope_gravity`) and ``timestep =
WALKER_TIMESTEP`` there. :func:`walker_scene_spec` builds the standalone model (floor, gravity,
actuators) for tests, plots and the plain-MuJoCo expert rollout.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import torch

from locomimic.scene.entity import ActuatorCfg, EntityCfg, InitialStateCfg, add_pd_actuators

WALKER_XML = Path(__file__).with_name("walker.xml")

SLOPE_RAD = 0.2
"""Virtual slope: gravity is rotated by this angle about +y (0.2 rad = 11.46 deg)."""
WALKER_TIMESTEP = 0.001
TORSO_START_HEIGHT = 1.3
"""Torso centre height [m] at slide_z = 0, where both feet just touch the floor."""
FOOT_RADIUS = 0.05


def slope_gravity(slope_rad: float = SLOPE_RAD, g: float = 9.81) -> tuple[float, float, float]:
    """Gravity vector of the virtual slope: ``(g sin a, 0, -g cos a)``; downhill is +x."""
    return (g * math.sin(slope_rad), 0.0, -g * math.cos(slope_rad))


WALKER_GRAVITY = slope_gravity()

JOINT_NAMES = ("slide_x", "slide_z", "torso_pitch", "left_hip_lock", "left_knee", "hip", "right_knee")
ACTION_JOINT_NAMES = ("hip", "left_knee", "right_knee")
ACTION_LIMITS = (0.5, 0.3, 0.3)
"""Symmetric target limits of ``ACTION_JOINT_NAMES`` [rad, m, m] (the original ctrl ranges)."""
FOOT_SITE_NAMES = ("left_foot", "right_foot")
"""Sites at the foot-sphere centres; the touch sensors ``<site>_touch`` read their contact force."""
FOOT_BODY_NAMES = ("left_foot", "right_foot")

# Indices into JOINT_NAMES.
SLIDE_X, SLIDE_Z, TORSO_PITCH, LEFT_HIP_LOCK, LEFT_KNEE, HIP, RIGHT_KNEE = range(7)
ACTION_JOINT_IDS = [HIP, LEFT_KNEE, RIGHT_KNEE]

OBS_NAMES = (
    "slide_x", "slide_z", "torso_pitch",
    "slide_x_vel", "slide_z_vel",
    "hip", "left_knee", "right_knee",
    "hip_vel", "left_knee_vel", "right_knee_vel",
)  # fmt: skip
_OBS_POS_IDS = [SLIDE_X, SLIDE_Z, TORSO_PITCH]
_OBS_BASE_VEL_IDS = [SLIDE_X, SLIDE_Z]

WALKER_ACTUATORS = (
    # The original's hip gain (kp 5, kd 1) cannot swing the leg through in time on this slope (the
    # walker falls within 1-4 s); kp 30, kd 3 is the middle of the gain range where the FSM expert
    # walks from every tested start, slope (10-14 deg) and control rate.
    ActuatorCfg(joint_names_expr=("hip",), stiffness=30.0, damping=3.0, effort_limit=50.0),
    ActuatorCfg(joint_names_expr=(".*_knee",), stiffness=1000.0, damping=100.0, effort_limit=500.0),
)

INIT_FORWARD_SPEED = 0.75
"""Launch speed [m/s] down the slope. Like a physical passive walker, it is started with a push:
from rest on a 10 deg slope the first step lands ahead of a body too slow to vault over it."""

WALKER_INIT_STATE = InitialStateCfg(
    joint_pos={".*": 0.0},
    joint_vel={".*": 0.0, "slide_x": INIT_FORWARD_SPEED},
)


def walker_spec() -> mujoco.MjSpec:
    """The robot alone: no floor, no actuators (the Scene adds its terrain and the PD actuators)."""
    return mujoco.MjSpec.from_file(str(WALKER_XML))


WALKER_ENTITY_CFG = EntityCfg(spec_fn=walker_spec, init_state=WALKER_INIT_STATE, actuators=WALKER_ACTUATORS)


def walker_scene_spec(
    slope_rad: float = SLOPE_RAD, actuators: tuple[ActuatorCfg, ...] = WALKER_ACTUATORS
) -> mujoco.MjSpec:
    """Standalone model for plain MuJoCo: robot + floor plane at z = 0 + slope gravity + PD actuators."""
    spec = walker_spec()
    spec.option.gravity = slope_gravity(slope_rad)
    spec.option.timestep = WALKER_TIMESTEP
    spec.worldbody.add_geom(  # contact bits explicit: the MJCF's default class turns them off
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=(0.0, 0.0, 0.05),
        contype=1,
        conaffinity=1,
        rgba=(0.35, 0.4, 0.45, 1.0),
    )
    add_pd_actuators(spec, actuators, owner="passive_walker")
    return spec


def leg_pitch(joint_pos: torch.Tensor) -> torch.Tensor:
    """World pitch of (left, right) leg, positive with the foot ahead of the hip. ``[N, 7] -> [N, 2]``."""
    left = joint_pos[:, LEFT_HIP_LOCK] - joint_pos[:, TORSO_PITCH]
    right = joint_pos[:, HIP] - joint_pos[:, TORSO_PITCH]
    return torch.stack((left, right), dim=-1)


def walker_observation(joint_pos: torch.Tensor, joint_vel: torch.Tensor) -> torch.Tensor:
    """The 11-D observation ``OBS_NAMES`` from joint states in ``JOINT_NAMES`` order. ``[N, 7] x2 -> [N, 11]``."""
    return torch.cat(
        (
            joint_pos[:, _OBS_POS_IDS],
            joint_vel[:, _OBS_BASE_VEL_IDS],
            joint_pos[:, ACTION_JOINT_IDS],
            joint_vel[:, ACTION_JOINT_IDS],
        ),
        dim=-1,
    )
