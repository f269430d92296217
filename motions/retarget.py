"""Retarget G1 motion clips to the MyoFullBody skeleton by joint meaning, with no download.

The G1 clips the project has (the synthesized walk, a retargeted LAFAN1 CSV) become MyoFullBody
clips in the project's NPZ format, with names:

1. **Pelvis.** The root turns as the G1's pelvis, composed with :data:`FACING` (the MyoFullBody faces
   world ``-y`` at its zero pose, the G1 ``+x``). Its horizontal path is the G1's scaled by the ratio
   of leg lengths (hip to ankle, 1.23), so that steps of the same joint angles cover the ground they
   cover on the G1; its height is set per frame so that the lower foot stands as high above the floor
   as the G1's lower sole does, times the same ratio (on the floor for a planted foot).
2. **Joints by meaning** (:data:`JOINT_MAP`): hip flexion / adduction / rotation, knee, ankle, subtalar,
   the three lumbar angles, elbow flexion and pronation each follow one G1 joint,
   ``q = gain (q_g1 - q_g1_ref)``. The gain is the least-squares fit of the two joints' effect on the
   same segment: the rotation of that segment (in the world) per radian of the joint, with the joint's
   coupled followers moving too, both skeletons standing straight with hanging arms (the G1's elbows at
   90 degrees are its straight arm, :data:`G1_REFERENCE_POSE`). It carries the sign, and for the lumbar
   spine the share of the trunk's bend that one driving angle makes through its five coupled
   vertebrae (0.53).
3. **Arms by direction.** The shoulder's elevation plane, elevation and rotation have no G1 joint of
   the same meaning (the G1's pitch / roll / yaw are another parameterisation, singular where
   MyoFullBody's is not), so damped least squares finds the three shoulder angles and the elbow (from
   its mapped angle) that point the upper arm and the forearm the way the G1's point, in the world frame.
4. Joint limits clip every angle; :class:`~locomimic.robots.myofullbody.couplings.JointCoupling` sets the
   coupled joints (vertebrae, shoulder girdle, knee translations, patella); forward kinematics of the full
   model gives every body's pose, finite differences the velocities. Finger joints stay at 0: a clip of
   the full model's 122 joints, which the ``locked_fingers`` variant (82 joints) reads by name.

Limits: the G1 has no neck, toes or fingers (held at 0); wrist flexion and deviation are held at 0 too (at the
matched straight-arm pose the two hands are a quarter turn apart about the forearm, so neither G1 wrist
joint moves the hand as they do); its waist has three joints where MyoFullBody bends
through six vertebrae; the subtalar axis is oblique, so ankle roll is followed at 0.79 and clipped to
+-0.35 rad; planted feet slide where the two legs' proportions differ (``slide`` in
:func:`foot_contact_report`), a few centimetres on the walk.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

from locomimic.deploy.kinematics import posed_frames
from locomimic.motions.convert import clip_from_qpos, resample
from locomimic.motions.formats import MotionClip, MotionFormatError, load_csv, save_npz
from locomimic.utils.math import quat_box_minus

FACING = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
"""wxyz: 90 degrees about world z, turning MyoFullBody's forward (``-y`` of its root frame) to ``+x``."""
G1_REFERENCE_POSE = {"left_elbow_joint": np.pi / 2, "right_elbow_joint": np.pi / 2}
"""G1 joint angles [rad] of the straight pose the gains are measured at (others 0): the G1's elbow at 0
holds the forearm horizontal; at 90 degrees the arm hangs straight, as MyoFullBody's at 0."""

JOINT_MAP: tuple[tuple[str, str, str], ...] = tuple(
    (g1.format(side=side), myo.format(s=side[0]), body.format(s=side[0]))
    for side in ("left", "right")
    for g1, myo, body in (
        ("{side}_hip_pitch_joint", "hip_flexion_{s}", "femur_{s}"),
        ("{side}_hip_roll_joint", "hip_adduction_{s}", "femur_{s}"),
        ("{side}_hip_yaw_joint", "hip_rotation_{s}", "femur_{s}"),
        ("{side}_knee_joint", "knee_angle_{s}", "tibia_{s}"),
        ("{side}_ankle_pitch_joint", "ankle_angle_{s}", "talus_{s}"),
        ("{side}_ankle_roll_joint", "subtalar_angle_{s}", "calcn_{s}"),
        ("{side}_elbow_joint", "elbow_flex_{s}", "ulna_{s}"),
        ("{side}_wrist_roll_joint", "pro_sup_{s}", "radius_{s}"),
    )
) + (
    ("waist_yaw_joint", "axial_rotation", "torso"),
    ("waist_roll_joint", "lat_bending", "torso"),
    ("waist_pitch_joint", "flex_extension", "torso"),
)
"""(G1 joint, MyoFullBody joint, the MyoFullBody body whose rotation the pair is fitted on)."""

ARM_JOINTS = {s: (f"elv_angle_{s}", f"shoulder_elv_{s}", f"shoulder_rot_{s}", f"elbow_flex_{s}") for s in ("l", "r")}
"""The joints the arm solve moves (the elbow starts at its :data:`JOINT_MAP` angle)."""
ARM_POINTS_MYO = {s: (f"humerus_{s}", f"ulna_{s}", f"lunate_{s}") for s in ("l", "r")}
"""Shoulder, elbow and wrist of each MyoFullBody arm (body origins)."""
ARM_POINTS_G1 = {
    s: (f"{side}_shoulder_roll_link", f"{side}_elbow_link", f"{side}_wrist_roll_link")
    for s, side in (("l", "left"), ("r", "right"))
}
IK_ITERATIONS = 30
IK_DAMPING = 1e-3
IK_TOLERANCE = 1e-4
"""The shoulder solve stops when the arm directions (unit vectors) are this close, or its step this small [rad]."""
ARM_WARN = 0.05
"""A larger arm-direction error anywhere in a clip (a pose beyond MyoFullBody's joint limits) is warned about."""


@dataclass(frozen=True)
class _Models:
    g1: mujoco.MjModel
    myo: mujoco.MjModel
    myo_joints: tuple[str, ...]
    coupling: object
    gains: dict[str, float]
    scale: float


@functools.cache
def _models() -> _Models:
    from locomimic.robots import myofullbody as mf
    from locomimic.robots.myofullbody.couplings import JointCoupling
    from locomimic.robots.unitree_g1 import JOINT_NAMES, g1_model

    g1 = g1_model(with_actuators=False)
    myo = mf.myofullbody_model("full")
    joints = mf.joint_names("full")
    coupling = JointCoupling.of(myo, joints)
    g1_ref = np.array([G1_REFERENCE_POSE.get(n, 0.0) for n in JOINT_NAMES])
    myo_ref = np.asarray(coupling.apply(np.zeros(len(joints))))
    g1_data, myo_data = mujoco.MjData(g1), mujoco.MjData(myo)

    def segment_axis(model, data, set_pose, q0, i, body, eps=1e-4) -> np.ndarray:
        """World rotation of ``body`` per radian of joint ``i`` about ``q0`` (central difference)."""
        quats = []
        for sign in (1.0, -1.0):
            q = q0.copy()
            q[i] += sign * eps
            set_pose(q)
            mujoco.mj_kinematics(model, data)
            quats.append(torch.from_numpy(data.xquat[model.body(body).id].copy()))
        return quat_box_minus(quats[0], quats[1]).numpy() / (2 * eps)

    def set_g1(q):
        g1_data.qpos[:] = g1.qpos0
        g1_data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        g1_data.qpos[7:] = q

    def set_myo(q):
        myo_data.qpos[:3] = 0.0
        myo_data.qpos[3:7] = FACING
        myo_data.qpos[7:] = coupling.apply(q)

    gains = {}
    for g1_joint, myo_joint, body in JOINT_MAP:
        g1_id = g1.joint(g1_joint).id
        a_g1 = segment_axis(g1, g1_data, set_g1, g1_ref, JOINT_NAMES.index(g1_joint), g1.body(g1.jnt_bodyid[g1_id]).name)
        a_myo = segment_axis(myo, myo_data, set_myo, myo_ref, joints.index(myo_joint), body)
        gains[myo_joint] = float(a_g1 @ a_myo / (a_myo @ a_myo))
    set_g1(g1_ref)
    mujoco.mj_kinematics(g1, g1_data)
    set_myo(myo_ref)
    mujoco.mj_kinematics(myo, myo_data)
    leg = lambda model, data, hip, ankle: np.linalg.norm(data.xpos[model.body(hip).id] - data.xpos[model.body(ankle).id])  # noqa: E731
    scale = leg(myo, myo_data, "femur_l", "talus_l") / leg(g1, g1_data, "left_hip_pitch_link", "left_ankle_roll_link")
    return _Models(g1, myo, joints, coupling, gains, float(scale))


def joint_gains() -> dict[str, float]:
    """``{MyoFullBody joint: gain}`` of :data:`JOINT_MAP` (see the module docstring)."""
    return dict(_models().gains)


def leg_scale() -> float:
    """MyoFullBody's hip-to-ankle length over the G1's (the root path's scale)."""
    return _models().scale


class _Arms:
    """Damped least squares on both arms' shoulder and elbow angles, matching their segment directions."""

    def __init__(self, models: _Models):
        m = models.myo
        self.model, self.data, self.coupling = m, mujoco.MjData(m), models.coupling
        names = models.myo_joints
        self.cols = [names.index(j) for s in ("l", "r") for j in ARM_JOINTS[s]]
        self.lo = np.array([m.jnt_range[m.joint(names[c]).id, 0] for c in self.cols])
        self.hi = np.array([m.jnt_range[m.joint(names[c]).id, 1] for c in self.cols])
        self.points = [[m.body(b).id for b in ARM_POINTS_MYO[s]] for s in ("l", "r")]

    def directions(self, root_pos, root_quat, q) -> np.ndarray:
        """``[12]`` unit upper-arm and forearm directions of the left then the right arm."""
        d = self.data
        d.qpos[:3], d.qpos[3:7], d.qpos[7:] = root_pos, root_quat, self.coupling.apply(q)
        mujoco.mj_kinematics(self.model, d)
        return np.concatenate([_unit_segments(d.xpos[ids]) for ids in self.points])

    def solve(self, root_pos, root_quat, q, target: np.ndarray) -> tuple[np.ndarray, float]:
        q = q.copy()
        for _ in range(IK_ITERATIONS):
            err = target - self.directions(root_pos, root_quat, q)
            if np.abs(err).max() < IK_TOLERANCE:
                break
            jac = np.empty((12, len(self.cols)))
            base = target - err
            for k, c in enumerate(self.cols):
                dq = q.copy()
                dq[c] += 1e-5
                jac[:, k] = (self.directions(root_pos, root_quat, dq) - base) / 1e-5
            step = jac.T @ np.linalg.solve(jac @ jac.T + IK_DAMPING * np.eye(12), err)
            before = q[self.cols].copy()
            q[self.cols] = np.clip(before + step, self.lo, self.hi)
            if np.abs(q[self.cols] - before).max() < IK_TOLERANCE:  # converged, or held by a limit
                break
        err = target - self.directions(root_pos, root_quat, q)
        return q, float(np.abs(err).max())


def _unit_segments(points: np.ndarray) -> np.ndarray:
    """Shoulder->elbow and elbow->wrist unit vectors of ``points [3, 3]``, flattened ``[6]``."""
    seg = np.diff(points, axis=0)
    return (seg / np.linalg.norm(seg, axis=1, keepdims=True)).reshape(-1)


def retarget_g1_clip(clip: MotionClip, progress: bool = False) -> MotionClip:
    """A G1 clip (its 29 joints by name and its ``pelvis`` body) as a MyoFullBody clip of the full model:
    122 joints, 101 bodies, the same frames and fps."""
    from locomimic.robots import myofullbody as mf
    from locomimic.robots.unitree_g1 import JOINT_NAMES, ROOT_BODY_NAME, sole_heights

    try:
        g1_clip = clip.select(JOINT_NAMES, [ROOT_BODY_NAME], source="retarget_g1_clip")
    except MotionFormatError as e:
        raise MotionFormatError(f"retarget_g1_clip: expected a G1 clip with its 29 joints and the pelvis: {e}") from e
    models = _models()
    g1, myo = models.g1, models.myo
    names = models.myo_joints
    cols = [names.index(myo_joint) for _, myo_joint, _ in JOINT_MAP]
    g1_cols = [JOINT_NAMES.index(g1_joint) for g1_joint, _, _ in JOINT_MAP]
    gains = np.array([models.gains[myo_joint] for _, myo_joint, _ in JOINT_MAP])
    g1_ref = np.array([G1_REFERENCE_POSE.get(JOINT_NAMES[c], 0.0) for c in g1_cols])
    lo = np.array([myo.jnt_range[myo.joint(names[c]).id, 0] for c in cols])
    hi = np.array([myo.jnt_range[myo.joint(names[c]).id, 1] for c in cols])
    g1_points = [[g1.body(b).id for b in ARM_POINTS_G1[s]] for s in ("l", "r")]

    T = g1_clip.num_frames
    g1_pos = g1_clip.body_pos_w[:, 0].astype(np.float64)
    g1_quat = g1_clip.body_quat_w[:, 0].astype(np.float64)
    g1_joints = g1_clip.joint_pos.astype(np.float64)
    root_pos = np.empty((T, 3))
    root_quat = np.empty((T, 4))
    joint_pos = np.zeros((T, len(names)))
    arms = _Arms(models)
    g1_data = mujoco.MjData(g1)
    q = np.zeros(len(names))
    worst = 0.0
    for t in range(T):
        g1_data.qpos[:3], g1_data.qpos[3:7], g1_data.qpos[7:] = g1_pos[t], g1_quat[t], g1_joints[t]
        mujoco.mj_kinematics(g1, g1_data)
        target = np.concatenate([_unit_segments(g1_data.xpos[ids]) for ids in g1_points])
        g1_sole = max(float(sole_heights(g1, g1_data).min()), 0.0)

        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, g1_quat[t], FACING)
        pos = np.concatenate([g1_pos[0, :2] + models.scale * (g1_pos[t, :2] - g1_pos[0, :2]), [models.scale * g1_pos[t, 2]]])
        q[cols] = np.clip(gains * (g1_joints[t, g1_cols] - g1_ref), lo, hi)
        q, err = arms.solve(pos, quat, q, target)  # from the previous frame's shoulders and the mapped elbows
        worst = max(worst, err)
        q = np.asarray(models.coupling.apply(q))
        # ground the lower foot as high as the G1's lower sole, scaled
        d = arms.data
        d.qpos[:3], d.qpos[3:7], d.qpos[7:] = pos, quat, q
        mujoco.mj_kinematics(myo, d)
        pos[2] += models.scale * g1_sole - mf.sole_heights(myo, d).min()
        root_pos[t], root_quat[t], joint_pos[t] = pos, quat, q
    if worst > ARM_WARN:
        warnings.warn(f"retarget_g1_clip: the arms miss the G1's directions by up to {worst:.3f} (a joint limit holds them)",
                      stacklevel=2)
    return clip_from_qpos(myo, root_pos, root_quat, joint_pos, g1_clip.fps, names, mf.BODY_NAMES, progress=progress)


def retarget_file(in_path: str | Path, out_path: str | Path, input_fps: float = 30.0, output_fps: float = 50.0,
                  progress: bool = False) -> MotionClip:
    """A G1 motion NPZ, or a retargeted LAFAN1 G1 CSV (resampled from ``input_fps`` to ``output_fps``),
    retargeted to MyoFullBody and written to ``out_path``; returns the clip."""
    from locomimic.motions.formats import load_npz
    from locomimic.robots.unitree_g1 import JOINT_NAMES, g1_model

    in_path = Path(in_path)
    if in_path.suffix.lower() == ".csv":
        root_pos, root_quat, g1_joints = load_csv(in_path)
        root_pos, root_quat, g1_joints = resample(root_pos, root_quat, g1_joints, input_fps, output_fps)
        g1_clip = clip_from_qpos(g1_model(with_actuators=False), root_pos, root_quat, g1_joints, output_fps,
                                 JOINT_NAMES, ["pelvis"])
    else:
        g1_clip = load_npz(in_path)
    clip = retarget_g1_clip(g1_clip, progress=progress)
    save_npz(clip, out_path)
    return clip


def default_walk_clip_path() -> Path:
    """``$LOCOMIMIC_CACHE/motions/walk_myofullbody_r2.npz``: the embedded G1 walk retargeted (made when missing)."""
    from locomimic.motions.synth import cached_clip_path, default_walk_clip_path as g1_walk

    path = cached_clip_path("walk_myofullbody")
    if not path.exists():
        from locomimic.motions.formats import load_npz

        save_npz(retarget_g1_clip(load_npz(g1_walk())), path)  # atomic: parallel workers never read half a file
    return path


def foot_contact_report(clip: MotionClip, contact_height: float = 0.01) -> dict[str, float]:
    """How the feet of a MyoFullBody clip meet the floor, from forward kinematics of its stored state.

    ``lowest``: the lowest point of either foot over the clip [m] (below 0: in the floor); ``lower_foot_max``:
    the highest the lower foot ever is (0 when a foot is always down); ``slide``: the largest horizontal
    speed of a foot while its lowest point is within ``contact_height`` of the floor [m/s].
    """
    from locomimic.robots import myofullbody as mf

    model = mf.myofullbody_model("full")
    heights = np.empty((clip.num_frames, 2))
    heel = np.empty((clip.num_frames, 2, 3))
    for t, data in enumerate(posed_frames(model, _qpos_from_clip(clip, model))):
        heights[t] = mf.sole_heights(model, data)
        heel[t] = data.xpos[[model.body("calcn_l").id, model.body("calcn_r").id]]
    speed = np.linalg.norm(np.gradient(heel[..., :2], 1.0 / clip.fps, axis=0), axis=-1)  # [T, 2]
    down = heights < contact_height
    return {
        "lowest": float(heights.min()),
        "lower_foot_max": float(heights.min(axis=1).max()),
        "slide": float(speed[down].max()) if down.any() else 0.0,
    }


def _qpos_from_clip(clip: MotionClip, model: mujoco.MjModel) -> np.ndarray:
    """``[T, nq]`` of a MyoFullBody clip: root from its root body, joints by name (others at ``qpos0``)."""
    from locomimic.robots import myofullbody as mf

    qpos = np.tile(model.qpos0, (clip.num_frames, 1))
    root = clip.body_names.index(mf.ROOT_BODY_NAME)
    qpos[:, :3], qpos[:, 3:7] = clip.body_pos_w[:, root], clip.body_quat_w[:, root]
    for j, name in enumerate(clip.joint_names):
        qpos[:, model.joint(name).qposadr[0]] = clip.joint_pos[:, j]
    return qpos
