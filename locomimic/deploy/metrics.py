"""What sim2sim reports: tracking errors against the reference (or the velocity command), and falls by the training
terminations.

Both are computed after the physics of a step against the reference (command) the policy was given for it,
as the env's commands and termination manager do. Falls use ``termination_terms`` (JSON: the
task's non-time-out terminations with their thresholds), so sim2sim and ``locomimic-eval`` count
the same events.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np

from locomimic.deploy.frames import (
    quat_apply,
    quat_apply_inverse,
    quat_conjugate,
    quat_error_magnitude,
    quat_mul,
    yaw_quat,
)
from locomimic.deploy.metadata import PolicyMetadata
from locomimic.deploy.observations import DeployState, anchor_poses

ERROR_UNITS = {
    "error_anchor_pos": "m", "error_anchor_rot": "rad", "error_body_pos": "m", "error_body_rot": "rad",
    "error_body_lin_vel": "m/s", "error_body_ang_vel": "rad/s", "error_joint_pos": "rad", "error_joint_vel": "rad/s",
}  # fmt: skip
"""The motion command's tracking errors (``MotionCommand.tracking_errors``) and their units."""
VELOCITY_ERROR_UNITS = {"error_vel_xy": "m/s", "error_vel_yaw": "rad/s"}
"""The velocity command's errors (``UniformVelocityCommand.tracking_errors``) and their units."""


class TrackingErrors:
    """:meth:`__call__` gives the motion command's eight errors for one state (body errors: means over bodies)."""

    def __init__(self, meta: PolicyMetadata, robot):
        self.bodies = meta.strings("body_names", "the tracking errors")
        field = "metadata field 'body_names'"
        self._body_ids = [robot.id_of(mujoco.mjtObj.mjOBJ_BODY, n, field) for n in self.bodies]

    def __call__(self, s: DeployState) -> dict[str, float]:
        robot, ref = s.robot, s.reference
        ks = [ref.index(n) for n in self.bodies]
        anchor_pos, anchor_quat, ref_anchor_pos, ref_anchor_quat = anchor_poses(s)
        # the reference's bodies around the robot's anchor: same heading, same x y, the reference's height
        shift = np.array([anchor_pos[0], anchor_pos[1], ref_anchor_pos[2]])
        turn = yaw_quat(quat_mul(anchor_quat, quat_conjugate(ref_anchor_quat)))
        turns = np.broadcast_to(turn, (len(ks), 4))
        rel_pos = shift + quat_apply(turns, ref.body_pos_w[ks] - ref_anchor_pos)
        rel_quat = quat_mul(turns, ref.body_quat_w[ks])
        body_pos, body_quat = robot.body_pos_w(self._body_ids), robot.body_quat_w(self._body_ids)
        lin_vel, ang_vel = robot.body_vel_w(self._body_ids)
        norm = lambda x: np.linalg.norm(x, axis=-1)  # noqa: E731
        return {
            "error_anchor_pos": float(norm(ref_anchor_pos - anchor_pos)),
            "error_anchor_rot": float(quat_error_magnitude(ref_anchor_quat, anchor_quat)),
            "error_body_pos": float(norm(rel_pos - body_pos).mean()),
            "error_body_rot": float(quat_error_magnitude(rel_quat, body_quat).mean()),
            "error_body_lin_vel": float(norm(ref.body_lin_vel_w[ks] - lin_vel).mean()),
            "error_body_ang_vel": float(norm(ref.body_ang_vel_w[ks] - ang_vel).mean()),
            "error_joint_pos": float(np.abs(ref.joint_pos - robot.model_joint_pos).mean()),
            "error_joint_vel": float(np.abs(ref.joint_vel - robot.model_joint_vel).mean()),
        }


class VelocityErrors:
    """:meth:`__call__` gives a velocity command's two errors for one state, as the env's command computes them: the
    root's xy velocity in its yaw frame against the command's ``(lin_vel_x, lin_vel_y)`` [m/s], and the world yaw
    rate against ``ang_vel_z`` [rad/s]."""

    def __init__(self, command_name: str):
        self.command_name = command_name

    def __call__(self, s: DeployState) -> dict[str, float]:
        cmd, robot = s.commands[self.command_name], s.robot
        lin_vel_w, ang_vel_w = (v[0] for v in robot.body_vel_w([robot.root_body_id]))
        lin_b = quat_apply_inverse(yaw_quat(robot.root_quat_w), lin_vel_w)
        return {
            "error_vel_xy": float(np.linalg.norm(cmd[:2] - lin_b[:2])),
            "error_vel_yaw": float(abs(cmd[2] - ang_vel_w[2])),
        }


# ---------------------------------------------------------------------- terminations: f(state, **params) -> bool
_DOWN = np.array([0.0, 0.0, -1.0])


def bad_anchor_height(s: DeployState, threshold: float, **_) -> bool:
    pos, _, ref_pos, _ = anchor_poses(s)
    return abs(ref_pos[2] - pos[2]) > threshold


def bad_anchor_ori(s: DeployState, threshold: float, **_) -> bool:
    _, quat, _, ref_quat = anchor_poses(s)
    return abs(quat_apply_inverse(ref_quat, _DOWN)[2] - quat_apply_inverse(quat, _DOWN)[2]) > threshold


def bad_body_height(s: DeployState, threshold: float, body_names: list[str], **_) -> bool:
    robot, ref = s.robot, s.reference
    ids = [robot.id_of(mujoco.mjtObj.mjOBJ_BODY, n, "termination term bad_body_height") for n in body_names]
    ref_z = ref.body_pos_w[[ref.index(n) for n in body_names], 2]
    return bool((np.abs(ref_z - robot.data.xpos[ids, 2]) > threshold).any())


def root_height_below(s: DeployState, minimum_height: float, **_) -> bool:
    return s.robot.root_pos_w[2] < minimum_height


def bad_orientation(s: DeployState, limit_angle: float, **_) -> bool:
    g = s.robot.model.opt.gravity
    up = -quat_apply_inverse(s.robot.root_quat_w, g / np.linalg.norm(g))[2]
    return np.arccos(np.clip(up, -1.0, 1.0)) > limit_angle


def joint_pos_out_of_bounds(s: DeployState, bounds: list[float], entity_cfg: dict | None = None, **_) -> bool:
    q = s.robot.model_joint_pos[s.robot.model_joint_ids(entity_cfg)]
    return bool(((q < bounds[0]) | (q > bounds[1])).any())


def root_terrain_height_below(s: DeployState, minimum_height: float, ray_height: float = 20.0, geom_groups=(0,),
                              **_) -> bool:  # fmt: skip
    """The root is less than ``minimum_height`` over the ground right under it (``mdp.root_terrain_height_below``)."""
    pos = s.robot.root_pos_w
    ground = s.robot.ground_z(pos[None] + np.array([0.0, 0.0, ray_height]), tuple(geom_groups))[0]
    return bool(pos[2] - np.nan_to_num(ground, nan=-np.inf) < minimum_height)


def illegal_contact(s: DeployState, body_names: list[str], threshold: float = 1.0, **_) -> bool:
    """A body whose name fully matches one of ``body_names`` touches something with more than ``threshold`` [N]
    (``mdp.illegal_contact``; MuJoCo's contacts of the state after the step)."""
    m, d = s.robot.model, s.robot.data
    force = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        bodies = {m.body(int(m.geom_bodyid[g])).name for g in (c.geom1, c.geom2)}
        if any(re.fullmatch(e, b) for e in body_names for b in bodies):
            mujoco.mj_contactForce(m, d, i, force)
            if np.linalg.norm(force[:3]) > threshold:
                return True
    return False


TERMINATIONS = {f.__name__: f for f in (bad_anchor_height, bad_anchor_ori, bad_body_height, root_height_below,
                                        root_terrain_height_below, bad_orientation, joint_pos_out_of_bounds,
                                        illegal_contact)}  # fmt: skip


class FallDetector:
    """The task's terminations (``termination_terms``); ones sim2sim does not know are listed in :attr:`unchecked`."""

    def __init__(self, meta: PolicyMetadata):
        table = meta.json("termination_terms", "counting falls")
        known = {n: e for n, e in table.items() if e["func"] in TERMINATIONS}
        self.terms = {n: (TERMINATIONS[e["func"]], e.get("params", {})) for n, e in known.items()}
        self.unchecked = [f"{n} ({e['func']})" for n, e in table.items() if e["func"] not in TERMINATIONS]

    def __call__(self, s: DeployState) -> list[str]:
        """Names of the terminations that hold in state ``s``."""
        return [name for name, (func, params) in self.terms.items() if func(s, **params)]
