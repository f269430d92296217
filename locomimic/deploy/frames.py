"""Rotation helpers in numpy for the deployment path, quaternions ``wxyz`` over the last axis (and the
one conversion from and to ``xyzw``, for the formats that store it).

They mirror :mod:`locomimic.utils.math` (the training side, in torch) formula for formula, because
the deployment loop must not import torch; ``tests/test_deploy.py`` checks the observations and
tracking errors built from them against the env's.
"""

from __future__ import annotations

import numpy as np


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """``[..., 4]`` quaternions stored ``xyzw`` (scipy's, GMR's, CSV order) in MuJoCo's ``wxyz``: a copy."""
    return q[..., [3, 0, 1, 2]]


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """``[..., 4]`` quaternions ``wxyz`` in ``xyzw`` order: a copy."""
    return q[..., [1, 2, 3, 0]]


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack((
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ), axis=-1)  # fmt: skip


def quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``v [..., 3]`` by ``q [..., 4]``."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(xyz, v)
    return v + w * t + np.cross(xyz, t)


def quat_apply_inverse(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return quat_apply(quat_conjugate(q), v)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """``[..., 3, 3]`` rotation matrices of unit quaternions."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack((
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ), axis=-1).reshape(q.shape[:-1] + (3, 3))  # fmt: skip


def matrix_first_two_columns(q: np.ndarray) -> np.ndarray:
    """The 6-D orientation the observations use, row by row ``(R00, R01, R10, R11, R20, R21)``: ``[..., 6]``."""
    return quat_to_matrix(q)[..., :, :2].reshape(q.shape[:-1] + (6,))


def yaw_from_quat(q: np.ndarray) -> np.ndarray:
    """The heading [rad] (rotation about world z) of ``q [..., 4]``."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_quat(q: np.ndarray) -> np.ndarray:
    """The heading (rotation about world z) part of ``q``."""
    yaw = yaw_from_quat(q)
    zeros = np.zeros_like(yaw)
    return np.stack((np.cos(yaw / 2), zeros, zeros, np.sin(yaw / 2)), axis=-1)


def quat_error_magnitude(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angle in ``[0, pi]`` between orientations ``a`` and ``b``."""
    d = quat_mul(quat_conjugate(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def subtract_frame_transforms(pos_a, quat_a, pos_b, quat_b) -> tuple[np.ndarray, np.ndarray]:
    """Pose of frame b in frame a: ``T_a^-1 T_b``."""
    inv = quat_conjugate(quat_a)
    return quat_apply(inv, pos_b - pos_a), quat_mul(inv, quat_b)


def slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Spherical interpolation a fraction ``t`` of the way from ``q0`` to ``q1`` (the short way round)."""
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-6
    safe = np.maximum(sin_theta, 1e-6)
    w0 = np.where(small, 1 - t, np.sin((1 - t) * theta) / safe)
    w1 = np.where(small, t, np.sin(t * theta) / safe)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
