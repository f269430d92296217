"""The policy's observation vector from the MuJoCo state, in the order and widths the metadata lists.

``observation_names`` / ``observation_dims`` give the layout; ``observation_terms`` (JSON) says which
function each term is and with which parameters. A command term reads :attr:`DeployState.commands` (the
values the deploy side gives a command of the metadata's ``command_layout``, e.g. a velocity from
``--command``), else the motion reference (a tracking policy's command). Every function here is the numpy twin of the
training term of the same name (``locomimic.mdp``, the tracking and walker tasks' ``mdp``), reading
:class:`DeployState` instead of the env; clip and scale are applied as the observation manager does
(noise never: the robot's sensors bring their own). Real-robot conventions that differ from the
simulator's truth: the encoder bias is unknown (0 here).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from locomimic.deploy.frames import (
    matrix_first_two_columns,
    quat_apply,
    quat_apply_inverse,
    subtract_frame_transforms,
    yaw_quat,
)
from locomimic.deploy.metadata import MetadataError, PolicyMetadata
from locomimic.deploy.motion import MotionFrame
from locomimic.deploy.robot import DeployRobot


@dataclass
class DeployState:
    """What observation and termination terms read: the robot, the reference now, the last action."""

    robot: DeployRobot
    reference: MotionFrame | None
    """The motion reference at this step (tracking policies), else None."""
    last_action: np.ndarray  # [A] the policy's previous output, unclipped
    anchor_body_name: str | None = None
    commands: dict[str, np.ndarray] = field(default_factory=dict)
    """Values of the commands the deploy side fills (``command_layout``), by command term name, at this step."""


def _reference(s: DeployState) -> MotionFrame:
    if s.reference is None:
        raise MetadataError(f"{s.robot.meta.path}: an observation term reads the motion command, but the metadata "
                            f"names no 'anchor_body_name' (not a tracking policy)")  # fmt: skip
    return s.reference


def anchor_poses(s: DeployState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(robot anchor pos, quat, reference anchor pos, quat)``, world frame."""
    ref, robot = _reference(s), s.robot
    body = robot.id_of(mujoco.mjtObj.mjOBJ_BODY, s.anchor_body_name, "metadata field 'anchor_body_name'")
    k = ref.index(s.anchor_body_name)
    return robot.data.xpos[body], robot.data.xquat[body], ref.body_pos_w[k], ref.body_quat_w[k]


# ---------------------------------------------------------------------- terms: f(state, **params) -> [d]
def generated_commands(s: DeployState, command_name: str | None = None, **_) -> np.ndarray:
    """The command ``command_name`` as the deploy side gives it (:attr:`DeployState.commands`), else the motion
    command: reference joint positions then velocities (model order), ``[2 J]``."""
    if command_name in s.commands:
        return s.commands[command_name]
    ref = _reference(s)
    return np.concatenate((ref.joint_pos, ref.joint_vel))


def motion_anchor_pos_b(s: DeployState, **_) -> np.ndarray:
    """Reference anchor position in the robot's anchor frame, ``[3]``."""
    return subtract_frame_transforms(*anchor_poses(s))[0]


def motion_anchor_ori_b(s: DeployState, **_) -> np.ndarray:
    """Reference anchor orientation in the robot's anchor frame, 6-D, ``[6]``."""
    return matrix_first_two_columns(subtract_frame_transforms(*anchor_poses(s))[1])


def imu_lin_vel(s: DeployState, site_name: str, **_) -> np.ndarray:
    """The velocimeter at ``site_name``: that point's velocity in the site frame, ``[3]``."""
    site = s.robot.id_of(mujoco.mjtObj.mjOBJ_SITE, site_name, "observation term imu_lin_vel's site_name")
    return s.robot.site_lin_vel_local(site)


def base_lin_vel(s: DeployState, **_) -> np.ndarray:
    return s.robot.root_vel_b()[0]


def base_ang_vel(s: DeployState, **_) -> np.ndarray:
    return s.robot.root_vel_b()[1]


def projected_gravity(s: DeployState, **_) -> np.ndarray:
    g = s.robot.model.opt.gravity
    return quat_apply_inverse(s.robot.root_quat_w, g / np.linalg.norm(g))


def root_height(s: DeployState, **_) -> np.ndarray:
    return s.robot.root_pos_w[2:3]


def height_scan(s: DeployState, size=(1.6, 1.0), resolution: float = 0.1, ray_height: float = 20.0,
                offset: float = 0.0, max_height: float = 1.0, geom_groups=(0,), **_) -> np.ndarray:
    """The base's height over the ground at a grid around it turning with its yaw (``locomimic.mdp.height_scan``):
    base z minus each downward ray's hit z minus ``offset``, ``max_height`` where a ray hits nothing, ``[R]``."""
    xs = np.arange(-size[0] / 2, size[0] / 2 + 1e-9, resolution)
    ys = np.arange(-size[1] / 2, size[1] / 2 + 1e-9, resolution)
    gy, gx = np.meshgrid(ys, xs, indexing="ij")  # x varies fastest, as the env's grid_pattern
    offsets = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=-1)  # [R, 3]
    pos = s.robot.root_pos_w
    points = quat_apply(np.broadcast_to(yaw_quat(s.robot.root_quat_w), (len(offsets), 4)), offsets) + pos
    points[:, 2] = pos[2] + ray_height
    scan = pos[2] - s.robot.ground_z(points, tuple(geom_groups)) - offset
    return np.nan_to_num(scan, nan=max_height)


def joint_pos_rel(s: DeployState, entity_cfg: dict | None = None, **_) -> np.ndarray:
    """Joint positions minus the default pose (the MJCF keyframe ``init``: the env's), every joint in model
    order or ``entity_cfg``'s; the encoders' bias is the robot's own (0 here)."""
    ids = s.robot.model_joint_ids(entity_cfg)
    return (s.robot.model_joint_pos - s.robot.model_default_joint_pos)[ids]


def joint_vel_rel(s: DeployState, entity_cfg: dict | None = None, **_) -> np.ndarray:
    """Joint velocities minus the default velocities (the keyframe's; 0 for a robot standing still)."""
    ids = s.robot.model_joint_ids(entity_cfg)
    return (s.robot.model_joint_vel - s.robot.model_default_joint_vel)[ids]


def last_action(s: DeployState, **_) -> np.ndarray:
    return s.last_action


WALKER_POSITIONS = ("slide_x", "slide_z", "torso_pitch")
WALKER_BASE_VELOCITIES = ("slide_x", "slide_z")
WALKER_JOINTS = ("hip", "left_knee", "right_knee")


def walker_obs(s: DeployState, absolute_x: bool = False, **_) -> np.ndarray:
    """The passive walker's 11-D observation (``locomimic.robots.passive_walker.OBS_NAMES``); slot 0
    (``slide_x``, the distance walked) is 0 unless ``absolute_x``."""
    m, d = s.robot.model, s.robot.data
    q = lambda names: [d.qpos[m.jnt_qposadr[m.joint(n).id]] for n in names]  # noqa: E731
    v = lambda names: [d.qvel[m.jnt_dofadr[m.joint(n).id]] for n in names]  # noqa: E731
    obs = np.array(q(WALKER_POSITIONS) + v(WALKER_BASE_VELOCITIES) + q(WALKER_JOINTS) + v(WALKER_JOINTS))
    if not absolute_x:
        obs[0] = 0.0
    return obs


TERMS: dict[str, Callable[..., np.ndarray]] = {
    f.__name__: f
    for f in (generated_commands, motion_anchor_pos_b, motion_anchor_ori_b, imu_lin_vel, base_lin_vel, base_ang_vel,
              projected_gravity, root_height, height_scan, joint_pos_rel, joint_vel_rel, last_action, walker_obs)
}  # fmt: skip
"""Observation functions by the training term's function name (``observation_terms[*].func``)."""


class ObservationBuilder:
    """The policy input ``[D]`` float32 from a :class:`DeployState`, term by term as the metadata lists."""

    def __init__(self, meta: PolicyMetadata):
        self.path = meta.path
        self.layout = meta.observation_layout
        table = meta.json("observation_terms", "what each observation term computes")
        self._terms = []
        for name, dim in self.layout:
            entry = table.get(name)
            if entry is None:
                raise MetadataError(f"{meta.path}: metadata field 'observation_terms' has no entry for term {name!r}")
            func = TERMS.get(entry.get("func"))
            if func is None:
                raise MetadataError(f"{meta.path}: observation term {name!r} is {entry.get('func')!r}, which sim2sim "
                                    f"does not compute (it knows {sorted(TERMS)})")  # fmt: skip
            if entry.get("history_length", 0):
                raise MetadataError(f"{meta.path}: observation term {name!r} stacks history, which sim2sim does not")
            self._terms.append((name, dim, func, entry.get("params", {}), entry.get("clip"), entry.get("scale")))
        self.dim = sum(dim for _, dim in self.layout)

    def compute(self, state: DeployState) -> np.ndarray:
        parts = []
        for name, dim, func, params, clip, scale in self._terms:
            x = np.asarray(func(state, **params), dtype=np.float64).reshape(-1)
            if x.shape[0] != dim:
                raise MetadataError(f"{self.path}: observation term {name!r} gives {x.shape[0]} values, metadata "
                                    f"field 'observation_dims' says {dim}")  # fmt: skip
            if clip is not None:
                x = np.clip(x, *clip)
            if scale is not None:
                x = x * scale
            parts.append(x)
        return np.concatenate(parts).astype(np.float32)
