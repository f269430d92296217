"""Rotation math on batched torch tensors.

Quaternions are ``wxyz`` (MuJoCo's order) everywhere in locomimic; formats that store ``xyzw``
convert once at the edge (see :mod:`locomimic.motions.formats`). Every function broadcasts over
leading dimensions: ``[..., 4]`` quaternions and ``[..., 3]`` vectors.
"""

from __future__ import annotations

import torch

# Bilinear maps as tables over the 16 products q_i p_j (index 4 i + j): ``out_k = sum_ij T[4i+j, k] q_i p_j``.
# One broadcast product and one reduction replace the ~30 element-wise kernels of the written-out
# formulas (launch overhead dominates these ops at any batch size the env runs). No matmul, so
# TF32 settings (``torch.set_float32_matmul_precision``) cannot touch rotation math.
_HAMILTON = [  # (i, j, k, sign): the product a * b
    (0, 0, 0, 1), (1, 1, 0, -1), (2, 2, 0, -1), (3, 3, 0, -1),
    (0, 1, 1, 1), (1, 0, 1, 1), (2, 3, 1, 1), (3, 2, 1, -1),
    (0, 2, 2, 1), (1, 3, 2, -1), (2, 0, 2, 1), (3, 1, 2, 1),
    (0, 3, 3, 1), (1, 2, 3, 1), (2, 1, 3, -1), (3, 0, 3, 1),
]
_ROTATION = [  # (i, j, k, coefficient): the row-major rotation matrix of a unit quaternion from q_i q_j
    (0, 0, 0, 1), (1, 1, 0, 1), (2, 2, 0, -1), (3, 3, 0, -1),   # ww + xx - yy - zz
    (1, 2, 1, 2), (0, 3, 1, -2),                                # 2 (xy - wz)
    (1, 3, 2, 2), (0, 2, 2, 2),                                 # 2 (xz + wy)
    (1, 2, 3, 2), (0, 3, 3, 2),                                 # 2 (xy + wz)
    (0, 0, 4, 1), (1, 1, 4, -1), (2, 2, 4, 1), (3, 3, 4, -1),   # ww - xx + yy - zz
    (2, 3, 5, 2), (0, 1, 5, -2),                                # 2 (yz - wx)
    (1, 3, 6, 2), (0, 2, 6, -2),                                # 2 (xz - wy)
    (2, 3, 7, 2), (0, 1, 7, 2),                                 # 2 (yz + wx)
    (0, 0, 8, 1), (1, 1, 8, -1), (2, 2, 8, -1), (3, 3, 8, 1),   # ww - xx - yy + zz
]
_CONSTANTS: dict[tuple, torch.Tensor] = {}


def _constant(name: str, like: torch.Tensor, build) -> torch.Tensor:
    """``build()`` (a CPU tensor) on ``like``'s device and dtype, made once per device and dtype."""
    key = (name, like.device, like.dtype)
    value = _CONSTANTS.get(key)
    if value is None:
        value = _CONSTANTS[key] = build().to(device=like.device, dtype=like.dtype)
    return value


def _table(name: str, entries: list, outputs: int, like: torch.Tensor) -> torch.Tensor:
    def build() -> torch.Tensor:
        table = torch.zeros(16, outputs)
        for i, j, k, c in entries:
            table[4 * i + j, k] = c
        return table

    return _constant(name, like, build)


def _bilinear(a: torch.Tensor, b: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    products = (a.unsqueeze(-1) * b.unsqueeze(-2)).flatten(-2)  # [..., 16]
    return (products.unsqueeze(-1) * table).sum(-2)


def normalize(x: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    return x / x.norm(dim=-1, keepdim=True).clamp_min(eps)


def quat_conjugate(q: torch.Tensor) -> torch.Tensor:
    return q * _constant("conjugate", q, lambda: torch.tensor([1.0, -1.0, -1.0, -1.0]))


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product ``a * b``."""
    return _bilinear(a, b, _table("hamilton", _HAMILTON, 4, a))


def quat_apply(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate ``v`` by unit quaternion ``q`` (frame b -> frame a for q = q_ab)."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


def quat_apply_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate ``v`` by the inverse of unit quaternion ``q`` (world -> body for q = q_wb)."""
    return quat_apply(quat_conjugate(q), v)


def quat_from_angle_axis(angle: torch.Tensor, axis: torch.Tensor) -> torch.Tensor:
    half = 0.5 * angle.unsqueeze(-1)
    return torch.cat((torch.cos(half), torch.sin(half) * normalize(axis)), dim=-1)


def axis_angle_from_quat(q: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """Rotation vector (axis * angle, angle in [0, pi]) of unit quaternion ``q``."""
    q = torch.where(q[..., :1] < 0, -q, q)
    sin_half = q[..., 1:].norm(dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(sin_half, q[..., :1])
    # angle / sin(angle/2) -> 2 as angle -> 0
    scale = torch.where(sin_half > eps, angle / sin_half.clamp_min(eps), torch.full_like(angle, 2.0))
    return q[..., 1:] * scale


def quat_from_rotvec(rotvec: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """Unit quaternion of rotation vector ``rotvec`` (axis * angle); inverse of :func:`axis_angle_from_quat`."""
    angle = rotvec.norm(dim=-1, keepdim=True)
    # sin(angle/2) / angle -> 1/2 as angle -> 0 (Taylor series keeps the gradient finite)
    k = torch.where(angle > eps, torch.sin(0.5 * angle) / angle.clamp_min(eps), 0.5 - angle.square() / 48.0)
    return torch.cat((torch.cos(0.5 * angle), rotvec * k), dim=-1)


def quat_error_magnitude(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Geodesic angle in [0, pi] between orientations ``a`` and ``b``. Shape ``[...]``."""
    return axis_angle_from_quat(quat_mul(quat_conjugate(a), b)).norm(dim=-1)


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``[..., 3, 3]`` of unit quaternion ``q``."""
    return _bilinear(q, q, _table("rotation", _ROTATION, 9, q)).unflatten(-1, (3, 3))


def matrix_first_two_columns(q: torch.Tensor) -> torch.Tensor:
    """The 6-D rotation representation: first two columns of the rotation matrix, ``[..., 6]``."""
    return quat_to_matrix(q)[..., :, :2].reshape(q.shape[:-1] + (6,))


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """The heading [rad] of ``q`` (wxyz): the yaw of its x axis in the world's xy plane, ``[...]``."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_quat(q: torch.Tensor) -> torch.Tensor:
    """The heading (rotation about world z) part of ``q``."""
    yaw = yaw_from_quat(q)
    zeros = torch.zeros_like(yaw)
    return torch.stack((torch.cos(yaw / 2), zeros, zeros, torch.sin(yaw / 2)), dim=-1)


def yaw_apply_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """``v`` (world frame) in the heading frame of ``q``: rotated by the inverse of :func:`yaw_quat` (e.g. a
    base's velocity as a velocity command reads it)."""
    return quat_apply_inverse(yaw_quat(q), v)


def subtract_frame_transforms(
    pos_a: torch.Tensor, quat_a: torch.Tensor, pos_b: torch.Tensor, quat_b: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pose of frame b expressed in frame a: ``T_a^-1 T_b``."""
    qa_inv = quat_conjugate(quat_a)
    return quat_apply(qa_inv, pos_b - pos_a), quat_mul(qa_inv, quat_b)


def slerp(q0: torch.Tensor, q1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Spherical interpolation; ``t`` broadcasts as ``[...]`` or ``[..., 1]``."""
    if t.dim() == q0.dim() - 1:
        t = t.unsqueeze(-1)
    dot = (q0 * q1).sum(-1, keepdim=True)
    q1 = torch.where(dot < 0, -q1, q1)
    dot = dot.abs().clamp(max=1.0)
    theta = torch.acos(dot)
    sin_theta = torch.sin(theta)
    small = sin_theta < 1e-6
    w0 = torch.where(small, 1 - t, torch.sin((1 - t) * theta) / sin_theta.clamp_min(1e-6))
    w1 = torch.where(small, t, torch.sin(t * theta) / sin_theta.clamp_min(1e-6))
    return normalize(w0 * q0 + w1 * q1)


def quat_box_minus(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Rotation vector taking ``b`` to ``a`` in the world frame: log(a * b^-1)."""
    return axis_angle_from_quat(quat_mul(a, quat_conjugate(b)))


def wrap_to_pi(x: torch.Tensor) -> torch.Tensor:
    return torch.remainder(x + torch.pi, 2 * torch.pi) - torch.pi


def quat_from_euler_xyz(roll: torch.Tensor, pitch: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Quaternion of intrinsic z-y'-x'' (yaw, then pitch, then roll) angles: ``q = q_z(yaw) q_y(pitch) q_x(roll)``."""
    cr, sr = torch.cos(roll * 0.5), torch.sin(roll * 0.5)
    cp, sp = torch.cos(pitch * 0.5), torch.sin(pitch * 0.5)
    cy, sy = torch.cos(yaw * 0.5), torch.sin(yaw * 0.5)
    return torch.stack(
        (
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ),
        dim=-1,
    )
