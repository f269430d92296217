"""A synthesized G1 walking clip, so tracking runs out of the box without motion-capture data.

The clip is built kinematically: a footstep plan gives each foot a pose at every frame (planted
in stance, a smooth lift of a few centimetres in swing), the pelvis follows the feet with a
lateral sway and a small heading twist, the arms swing against the legs, and damped
least-squares inverse kinematics on the CPU MuJoCo model finds the leg joints that put both
feet exactly where the plan says. It starts and ends standing in the default pose.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from locomimic.motions.convert import clip_from_qpos
from locomimic.motions.formats import MotionClip, save_npz
from locomimic.robots.unitree_g1 import (
    BODY_NAMES,
    FOOT_BODY_NAMES,
    FOOT_SITE_NAMES,
    JOINT_NAMES,
    default_qpos,
    g1_model,
    sole_heights,
)

STAND_S = 1.0
"""Standing time at the start and at the end of the clip [s]."""
DOUBLE_SUPPORT_FRACTION = 0.2
"""Part of each step with both feet down, at the step's start (weight transfer)."""
LIFT_DELAY_FRACTION = 0.1
"""Part of the swing at each end during which the foot moves only vertically, so it never scuffs."""
LIFT_HEIGHT = 0.065
"""Peak sole clearance of a swing foot [m]."""
SWAY_AMPLITUDE = 0.045
"""Lateral pelvis shift towards the stance foot [m]."""
YAW_AMPLITUDE = 0.06
"""Pelvis heading twist when one foot is a full step ahead [rad]; the waist undoes it for the torso."""
ARM_SWING_AMPLITUDE = 0.3
"""Shoulder pitch swing when one foot is a full step ahead [rad]."""
IK_TOLERANCE = 1e-5
"""Foot position [m] / orientation [rad] error at which the solver stops iterating."""
REACH_TOLERANCE = 1e-3
"""Largest foot error in the finished clip; more means the plan asked for an unreachable step."""


def _smooth(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 with ``sigma`` in frames, edges held constant."""
    radius = int(np.ceil(3 * sigma))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    padded = np.concatenate([np.repeat(x[:1], radius, 0), x, np.repeat(x[-1:], radius, 0)])
    return np.apply_along_axis(lambda c: np.convolve(c, kernel, mode="valid"), 0, padded)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    """0 -> 1 with zero velocity and acceleration at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """``[T, 4]`` wxyz quaternions of rotations about world z."""
    zeros = np.zeros_like(yaw)
    return np.stack((np.cos(yaw / 2), zeros, zeros, np.sin(yaw / 2)), axis=-1)


def _foot_trajectories(
    t: np.ndarray, step_time: float, speed: float, rng: np.random.Generator, feet_xy0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Foot site positions ``[T, 2, 3]`` (z: lift above standing) and the stance weight ``[T]``
    (+1 all on the left foot, -1 all on the right).

    The left foot steps first. Step k lands the swing foot k nominal step lengths ahead of the
    start; the first step is half a stride, and the last brings the feet side by side again.
    """
    walk_s = t[-1] - 2 * STAND_S
    num_steps = int(walk_s // step_time)
    if num_steps < 2:
        raise ValueError(
            f"synthesize_walk: duration {t[-1]:.2f} s leaves {walk_s:.2f} s to walk between the {STAND_S} s stands; "
            f"expected a duration of at least {2 * STAND_S + 2 * step_time:.2f} s (two steps of {step_time} s)"
        )
    step_length = speed * step_time
    # Footfalls: the landing x of each step, with a little seeded variety in length and width.
    landing_x = step_length * (np.arange(1, num_steps + 1) + rng.uniform(-0.1, 0.1, num_steps))
    landing_x[-1] = landing_x[-2]  # the last step closes the stance
    width_jitter = rng.uniform(-0.01, 0.01, num_steps)
    width_jitter[-1] = 0.0
    lift = LIFT_HEIGHT * (1 + rng.uniform(-0.1, 0.1, num_steps))

    feet = np.repeat(np.concatenate([feet_xy0, np.zeros((2, 1))], 1)[None], len(t), 0)  # [T, 2, 3]
    weight = np.zeros(len(t))
    last_landed = feet_xy0.copy()  # [2, 2] the xy where each foot last touched down
    for k in range(num_steps):
        foot = k % 2  # 0 left, 1 right
        t0 = STAND_S + k * step_time
        t_lift = t0 + DOUBLE_SUPPORT_FRACTION * step_time
        t1 = t0 + step_time
        start = last_landed[foot].copy()
        goal = np.array([landing_x[k], feet_xy0[foot, 1] + (1 - 2 * foot) * width_jitter[k]])
        s = (t - t_lift) / (t1 - t_lift)
        swing = (s >= 0) & (s <= 1)
        after = t > t1
        a = LIFT_DELAY_FRACTION
        progress = _min_jerk((s[swing] - a) / (1 - 2 * a))[:, None]
        feet[swing, foot, :2] = start + (goal - start) * progress
        feet[swing, foot, 2] = lift[k] * 16 * s[swing] ** 2 * (1 - s[swing]) ** 2
        feet[after, foot, :2] = goal
        last_landed[foot] = goal
        # Weight moves onto the stance foot during the double support, stays there in the swing.
        stance_sign = 1.0 if foot == 1 else -1.0
        shift = np.clip((t - t0) / (t_lift - t0), 0, 1)
        in_step = (t >= t0) & (t <= t1)
        previous = 0.0 if k == 0 else -stance_sign
        weight[in_step] = previous + (stance_sign - previous) * shift[in_step]
        if k == num_steps - 1:
            # Back onto both feet over one step time after the last touchdown.
            settle = np.clip((t - t1) / step_time, 0, 1)
            weight[after] = stance_sign * (1 - settle[after])
    return feet, weight


class _LegIK:
    """Damped least squares on both foot sites' positions and the feet's orientations."""

    def __init__(self, model: mujoco.MjModel):
        self.model, self.data = model, mujoco.MjData(model)
        self.site_ids = [model.site(n).id for n in FOOT_SITE_NAMES]
        self.body_ids = [model.body(n).id for n in FOOT_BODY_NAMES]
        leg_joints = [[model.joint(n) for n in JOINT_NAMES[6 * f: 6 * f + 6]] for f in range(2)]
        self.dofs = [np.array([j.dofadr[0] for j in leg]) for leg in leg_joints]
        self.qadr = [np.array([j.qposadr[0] for j in leg]) for leg in leg_joints]
        self.ranges = [np.array([j.range for j in leg]) for leg in leg_joints]
        self.jacp = np.zeros((3, model.nv))
        self.jacr = np.zeros((3, model.nv))

    def _errors(self, foot: int, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """``[6]`` world-frame position and rotation-vector errors of one foot."""
        d = self.data
        inverse, delta, err_rot = np.zeros(4), np.zeros(4), np.zeros(3)
        mujoco.mju_negQuat(inverse, d.xquat[self.body_ids[foot]])
        mujoco.mju_mulQuat(delta, quat, inverse)  # target * current^-1: the rotation still to go, in world
        mujoco.mju_quat2Vel(err_rot, delta, 1.0)
        return np.concatenate([pos - d.site_xpos[self.site_ids[foot]], err_rot])

    def solve(
        self, qpos: np.ndarray, feet_pos: np.ndarray, feet_quat: np.ndarray, iters: int = 50
    ) -> tuple[np.ndarray, float]:
        """Leg joints of ``qpos`` (root and other joints held) placing the feet; returns (qpos, max error)."""
        m, d = self.model, self.data
        d.qpos[:] = qpos
        damping = 1e-4
        for it in range(iters + 1):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            errors = [self._errors(f, feet_pos[f], feet_quat[f]) for f in range(2)]
            worst = max(np.abs(e).max() for e in errors)
            if worst < IK_TOLERANCE or it == iters:
                break
            for f in range(2):
                mujoco.mj_jacSite(m, d, self.jacp, self.jacr, self.site_ids[f])
                # A site's angular Jacobian is its body's, so this also drives the foot orientation.
                jac = np.concatenate([self.jacp, self.jacr])[:, self.dofs[f]]  # [6, 6]
                step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), errors[f])
                adr = self.qadr[f]
                d.qpos[adr] = np.clip(d.qpos[adr] + step, self.ranges[f][:, 0], self.ranges[f][:, 1])
        return d.qpos.copy(), worst


def synthesize_walk(
    duration_s: float = 10.0, fps: int = 50, speed: float = 0.5, step_time: float = 0.5, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """A straight walk along +x: ``(root_pos [T, 3], root_quat [T, 4] wxyz, joint_pos [T, 29], fps)``.

    ``speed`` [m/s] and ``step_time`` [s per step] set the step length; ``seed`` varies the
    footfalls by up to 10 % of a step. Joints are in ``JOINT_NAMES`` order. Deterministic.
    """
    if duration_s <= 0 or fps <= 0 or speed < 0 or step_time <= 0:
        raise ValueError(
            f"synthesize_walk: expected positive duration_s, fps, step_time and speed >= 0, got "
            f"{duration_s=}, {fps=}, {step_time=}, {speed=}"
        )
    model = g1_model(with_actuators=False)
    rng = np.random.default_rng(seed)
    num_frames = int(round(duration_s * fps)) + 1
    t = np.arange(num_frames) / fps
    ik = _LegIK(model)

    # The default pose, lowered until the soles touch the ground, fixes the feet's standing poses.
    q_default = default_qpos()
    ik.data.qpos[:] = q_default
    mujoco.mj_kinematics(model, ik.data)
    q_default[2] -= sole_heights(model, ik.data).min()
    ik.data.qpos[:] = q_default
    mujoco.mj_kinematics(model, ik.data)
    site0 = ik.data.site_xpos[ik.site_ids].copy()  # [2, 3]
    foot_quat0 = ik.data.xquat[ik.body_ids].copy()  # [2, 4]

    feet, weight = _foot_trajectories(t, step_time, speed, rng, site0[:, :2])
    feet[:, :, 2] += site0[:, 2]

    # The pelvis follows the feet's midpoint, sways over the stance foot and twists with the stride.
    step_length = max(speed * step_time, 1e-6)
    ahead = np.clip((feet[:, 0, 0] - feet[:, 1, 0]) / step_length, -1.5, 1.5)  # >0: left foot ahead
    ahead = _smooth(ahead, 0.1 * step_time * fps)
    root_pos = np.empty((num_frames, 3))
    pelvis_from_feet = q_default[:2] - site0[:, :2].mean(0)  # the sites sit under the balls of the feet
    root_pos[:, :2] = _smooth(feet[:, :, :2].mean(1), 0.35 * step_time * fps) + pelvis_from_feet
    root_pos[:, 1] += SWAY_AMPLITUDE * _smooth(weight, 0.2 * step_time * fps)
    root_pos[:, 2] = q_default[2]
    yaw = -YAW_AMPLITUDE * ahead
    root_quat = _yaw_quat(yaw)

    # Waist and arms are set directly; the loop below solves the legs.
    joint_pos = np.repeat(q_default[None, 7:], num_frames, 0)  # [T, 29]
    column = {n: i for i, n in enumerate(JOINT_NAMES)}
    joint_pos[:, column["waist_yaw_joint"]] = -yaw
    joint_pos[:, column["left_shoulder_pitch_joint"]] += ARM_SWING_AMPLITUDE * ahead
    joint_pos[:, column["right_shoulder_pitch_joint"]] -= ARM_SWING_AMPLITUDE * ahead

    q = q_default.copy()  # each frame's solve starts from the previous frame's legs
    worst = 0.0
    for i in range(num_frames):
        # qpos: root position 3, root quaternion 4, legs 12, waist and arms 17
        q[:3], q[3:7], q[19:] = root_pos[i], root_quat[i], joint_pos[i, 12:]
        q, err = ik.solve(q, feet[i], foot_quat0)
        worst = max(worst, err)
        joint_pos[i, :12] = q[7:19]
    if worst > REACH_TOLERANCE:
        raise RuntimeError(
            f"synthesize_walk: feet missed their targets by {worst:.4f} (m or rad): steps of "
            f"{speed=} m/s * {step_time=} s = {speed * step_time:.2f} m are longer than the G1's flat-footed "
            f"reach (about 0.3 m); lower speed or step_time"
        )
    return root_pos, root_quat, joint_pos, fps


def synthesize_walk_clip(
    duration_s: float = 10.0, fps: int = 50, speed: float = 0.5, step_time: float = 0.5, seed: int = 0
) -> MotionClip:
    """:func:`synthesize_walk` as a :class:`MotionClip` of every G1 body, velocities included."""
    root_pos, root_quat, joint_pos, fps = synthesize_walk(duration_s, fps, speed, step_time, seed)
    return clip_from_qpos(
        g1_model(with_actuators=False), root_pos, root_quat, joint_pos, fps, JOINT_NAMES, BODY_NAMES
    )


CACHE_REVISION = 2
"""Revision of the clips made on first use (in their cache file names): bumped when their contents change,
so an older cache is not read (2: body velocities from the model's kinematics)."""


def cached_clip_path(name: str) -> Path:
    """``$LOCOMIMIC_CACHE/motions/<name>_r<CACHE_REVISION>.npz`` (default cache ``~/.cache/locomimic``)."""
    root = Path(os.environ.get("LOCOMIMIC_CACHE", "~/.cache/locomimic")).expanduser()
    return root / "motions" / f"{name}_r{CACHE_REVISION}.npz"


def default_walk_clip_path() -> Path:
    """The embedded walk, ``$LOCOMIMIC_CACHE/motions/walk_r2.npz`` (:func:`cached_clip_path`), synthesized
    when missing."""
    path = cached_clip_path("walk")
    if not path.exists():
        save_npz(synthesize_walk_clip(), path)  # atomic: parallel workers never read half a file
    return path
