"""Turn root + joint trajectories into a :class:`MotionClip`: resampling, forward kinematics, velocities.

Velocities come from the model's kinematics, as the simulator computes them for the same state: the
generalized velocity ``qvel`` of every frame is the mean of the backward and forward differences of
``qpos`` (``mj_differentiatePos``: joints and root position by difference, the root's orientation by
the rotation between quaternions, one-sided at the two ends), and each body's world-frame linear
velocity (of its frame origin) and angular velocity follow from ``qpos`` / ``qvel`` through the
kinematic chain (``mj_kinematics``, ``mj_comPos``, ``mj_comVel``), read as
:class:`locomimic.scene.EntityData` reads the simulator's. A robot set to a frame's ``qpos`` / ``qvel``
therefore moves its bodies exactly at the clip's velocities.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np
import torch

from locomimic.deploy.kinematics import posed_frames
from locomimic.motions.formats import MotionClip, MotionFormatError, load_csv, save_npz
from locomimic.robots.unitree_g1 import JOINT_NAMES, g1_model
from locomimic.utils.math import slerp
from locomimic.utils.progress import track


def resample(root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray, input_fps: float,
             output_fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Resample a trajectory to ``output_fps``: lerp positions and joints, slerp the root quaternion.

    Output frames sit at ``k / output_fps`` for every ``k`` whose time lies within the input's span
    ``[0, (T - 1) / input_fps]``; both ends are kept when they fall on the output grid.
    Shapes: ``root_pos [T, 3]``, ``root_quat [T, 4]`` wxyz, ``joint_pos [T, J]``.
    """
    if input_fps <= 0 or output_fps <= 0:
        raise ValueError(f"resample: expected fps > 0, found input_fps={input_fps}, output_fps={output_fps}")
    num_in = root_pos.shape[0]
    if root_quat.shape[0] != num_in or joint_pos.shape[0] != num_in:
        raise ValueError(
            f"resample: frame counts differ: root_pos {num_in}, root_quat {root_quat.shape[0]}, "
            f"joint_pos {joint_pos.shape[0]}"
        )
    if num_in < 2 or input_fps == output_fps:
        return root_pos.copy(), root_quat.copy(), joint_pos.copy()
    duration = (num_in - 1) / input_fps
    # the small slack keeps the last frame when duration * output_fps is an integer up to rounding
    num_out = int(np.floor(duration * output_fps + 1e-6)) + 1
    frame = np.arange(num_out) * (input_fps / output_fps)  # fractional input frame of each output frame
    i0 = np.minimum(np.floor(frame).astype(np.int64), num_in - 2)
    alpha = frame - i0  # [num_out] in [0, 1]
    lerp = lambda x: x[i0] + alpha[:, None] * (x[i0 + 1] - x[i0])  # noqa: E731
    quat = slerp(torch.from_numpy(root_quat[i0]), torch.from_numpy(root_quat[i0 + 1]), torch.from_numpy(alpha)).numpy()
    return lerp(root_pos), quat.astype(root_quat.dtype, copy=False), lerp(joint_pos)


def clip_from_qpos(model: mujoco.MjModel, root_pos: np.ndarray, root_quat_wxyz: np.ndarray, joint_pos: np.ndarray,
                   fps: float, joint_names: Sequence[str] | None = None, body_names: Sequence[str] | None = None,
                   progress: bool = False) -> MotionClip:
    """Forward kinematics of every frame, and the velocities of the model's kinematics (module docstring).

    ``root_pos [T, 3]`` and ``root_quat_wxyz [T, 4]`` set the model's free joint; ``joint_pos [T, J]``
    holds the angles of ``joint_names`` (default: every hinge/slide joint in model order), placed
    into qpos by name. The clip keeps ``body_names`` (default: every body except the world).
    Joints of the model not named keep their ``qpos0`` value.
    """
    num_frames = root_pos.shape[0]
    if root_quat_wxyz.shape != (num_frames, 4) or root_pos.shape != (num_frames, 3) or joint_pos.ndim != 2 \
            or joint_pos.shape[0] != num_frames:
        raise ValueError(
            f"clip_from_qpos: expected root_pos [T, 3], root_quat_wxyz [T, 4], joint_pos [T, J]; found "
            f"{list(root_pos.shape)}, {list(root_quat_wxyz.shape)}, {list(joint_pos.shape)}"
        )
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if len(free) != 1:
        raise ValueError(f"clip_from_qpos: expected a model with exactly one free joint (the root), found {len(free)}")
    root_adr = model.jnt_qposadr[free[0]]

    if joint_names is None:
        one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        joint_names = [model.joint(j).name for j in range(model.njnt) if int(model.jnt_type[j]) in one_dof]
    joint_names = list(joint_names)
    if joint_pos.shape[1] != len(joint_names):
        raise ValueError(
            f"clip_from_qpos: joint_pos has {joint_pos.shape[1]} columns, "
            f"expected {len(joint_names)} (one per joint name)"
        )
    joint_ids = np.asarray([_id(model, mujoco.mjtObj.mjOBJ_JOINT, n, "joint") for n in joint_names], dtype=np.int64)
    joint_adr, joint_dofs = model.jnt_qposadr[joint_ids], model.jnt_dofadr[joint_ids]

    if body_names is None:
        body_names = [model.body(b).name for b in range(1, model.nbody)]
    body_names = list(body_names)
    body_ids = np.asarray([_id(model, mujoco.mjtObj.mjOBJ_BODY, n, "body") for n in body_names], dtype=np.int64)

    qpos = np.tile(model.qpos0, (num_frames, 1))
    qpos[:, root_adr:root_adr + 3] = root_pos
    qpos[:, root_adr + 3:root_adr + 7] = root_quat_wxyz
    qpos[:, joint_adr] = joint_pos
    qvel = qvel_from_qpos(model, qpos, 1.0 / fps)
    body_pos_w, body_quat_w, body_lin_vel_w, body_ang_vel_w = body_states(model, qpos, qvel, body_ids, progress)
    f32 = lambda x: np.ascontiguousarray(x, dtype=np.float32)  # noqa: E731
    return MotionClip(
        fps=float(fps),
        joint_names=joint_names,
        body_names=body_names,
        joint_pos=f32(joint_pos),
        joint_vel=f32(qvel[:, joint_dofs]),
        body_pos_w=f32(body_pos_w),
        body_quat_w=f32(body_quat_w),
        body_lin_vel_w=f32(body_lin_vel_w),
        body_ang_vel_w=f32(body_ang_vel_w),
    )


def qvel_from_qpos(model: mujoco.MjModel, qpos: np.ndarray, dt: float) -> np.ndarray:
    """Generalized velocities ``[T, nv]`` of the trajectory ``qpos [T, nq]`` sampled every ``dt`` seconds.

    Frame ``t`` gets the mean of the differences to ``t - 1`` and to ``t + 1`` (one of them at the ends;
    zero for one frame), each by ``mj_differentiatePos``: hinge and slide joints and the free joint's
    position by difference (world frame), quaternions (free and ball joints) by the rotation from one
    frame to the next, in the body frame as MuJoCo's ``qvel`` holds it. Exact for a constant-rate turn
    about a fixed axis, in the world or the body frame.
    """
    num_frames = qpos.shape[0]
    qvel = np.zeros((num_frames, model.nv))
    if num_frames < 2:
        return qvel
    step = np.empty((num_frames - 1, model.nv))  # step[t]: from frame t to t + 1
    for t in range(num_frames - 1):
        mujoco.mj_differentiatePos(model, step[t], dt, qpos[t], qpos[t + 1])
    qvel[0], qvel[-1] = step[0], step[-1]
    qvel[1:-1] = 0.5 * (step[:-1] + step[1:])
    return qvel


def body_states(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, body_ids: np.ndarray,
                progress: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World-frame ``(pos [T, B, 3], quat [T, B, 4] wxyz, lin_vel [T, B, 3], ang_vel [T, B, 3])`` of
    ``body_ids`` at each frame's ``qpos [T, nq]`` / ``qvel [T, nv]``: the linear velocity of each body's
    frame origin and its angular velocity, from MuJoCo's ``cvel`` as the simulator's views read it."""
    num_frames, num_bodies = qpos.shape[0], len(body_ids)
    pos, quat = np.empty((num_frames, num_bodies, 3)), np.empty((num_frames, num_bodies, 4))
    lin_vel, ang_vel = np.empty((num_frames, num_bodies, 3)), np.empty((num_frames, num_bodies, 3))
    roots = model.body_rootid[body_ids]
    frames = posed_frames(model, qpos, qvel)
    if progress:
        frames = track(frames, "forward kinematics", total=num_frames, unit="frame")
    for t, data in enumerate(frames):
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        pos[t], quat[t] = data.xpos[body_ids], data.xquat[body_ids]
        cvel = data.cvel[body_ids]  # [B, 6]: angular, then linear at the subtree com of the body's root
        ang_vel[t] = cvel[:, :3]
        lin_vel[t] = cvel[:, 3:] + np.cross(cvel[:, :3], pos[t] - data.subtree_com[roots])
    return pos, quat, lin_vel, ang_vel


def convert_csv(in_path: str | Path, out_path: str | Path, input_fps: float = 30.0, output_fps: float = 50.0,
                model: mujoco.MjModel | None = None, progress: bool = False) -> MotionClip:
    """Retargeted LAFAN1 G1 CSV -> NPZ: load, resample, forward kinematics, save. Returns the clip.

    The CSV's 29 joint columns follow the G1 joint order (``locomimic.robots.unitree_g1.JOINT_NAMES``);
    ``model`` defaults to the project's G1 and may be any model that has those joints and a free root.
    """
    root_pos, root_quat, joint_pos = load_csv(in_path)
    model = model if model is not None else g1_model(with_actuators=False)
    return save_g1_qpos_clip(model, root_pos, root_quat, joint_pos, input_fps, output_fps, in_path, out_path,
                             progress)


def save_g1_qpos_clip(model: mujoco.MjModel, root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray,
                      input_fps: float, output_fps: float, in_path: str | Path, out_path: str | Path,
                      progress: bool = False) -> MotionClip:
    """A G1 motion read from another tool's file (root pose, joints in the G1 order) -> resampled to
    ``output_fps``, bodies by forward kinematics, saved as the project's NPZ; errors name ``in_path``."""
    root_pos, root_quat, joint_pos = resample(root_pos, root_quat, joint_pos, input_fps, output_fps)
    try:
        clip = clip_from_qpos(model, root_pos, root_quat, joint_pos, output_fps, joint_names=JOINT_NAMES,
                              progress=progress)
    except ValueError as e:
        raise MotionFormatError(f"{in_path}: {e}") from e
    save_npz(clip, out_path)
    return clip


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, what: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        raise ValueError(f"clip_from_qpos: {what} {name!r} is not in the model")
    return i
