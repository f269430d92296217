import math

import mujoco
import numpy as np
import torch

from locomimic.utils import math as lm


def _random_quat(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    return lm.normalize(torch.randn(n, 4, generator=g))


def test_quat_mul_matches_mujoco():
    a, b = _random_quat(5, 0), _random_quat(5, 1)
    ours = lm.quat_mul(a, b)
    for i in range(5):
        ref = np.zeros(4)
        mujoco.mju_mulQuat(ref, a[i].double().numpy(), b[i].double().numpy())
        np.testing.assert_allclose(ours[i].numpy(), ref, atol=1e-6)


def test_quat_apply_and_inverse_match_mujoco():
    q = _random_quat(4)
    v = torch.randn(4, 3)
    rotated = lm.quat_apply(q, v)
    for i in range(4):
        ref = np.zeros(3)
        mujoco.mju_rotVecQuat(ref, v[i].double().numpy(), q[i].double().numpy())
        np.testing.assert_allclose(rotated[i].numpy(), ref, atol=1e-5)
    torch.testing.assert_close(lm.quat_apply_inverse(q, rotated), v, atol=1e-5, rtol=0)


def test_rotvec_round_trip_and_error_magnitude():
    rv = torch.tensor([[0.0, 0.0, 0.0], [0.3, -0.2, 0.1], [0.0, 0.0, math.pi - 1e-3]])
    torch.testing.assert_close(lm.axis_angle_from_quat(lm.quat_from_rotvec(rv)), rv, atol=1e-5, rtol=0)
    q = lm.quat_from_rotvec(rv)
    ident = torch.tensor([[1.0, 0, 0, 0]]).expand(3, 4)
    torch.testing.assert_close(lm.quat_error_magnitude(ident, q), rv.norm(dim=-1), atol=1e-5, rtol=0)
    # q and -q are the same rotation
    torch.testing.assert_close(lm.quat_error_magnitude(q, -q), torch.zeros(3), atol=1e-3, rtol=0)


def test_matrix_columns_and_yaw():
    q = lm.quat_from_angle_axis(torch.tensor([0.7]), torch.tensor([[0.0, 0.0, 1.0]]))
    m = lm.quat_to_matrix(q)[0]
    ref = np.zeros(9)
    mujoco.mju_quat2Mat(ref, q[0].double().numpy())
    np.testing.assert_allclose(m.numpy(), ref.reshape(3, 3), atol=1e-6)
    assert lm.matrix_first_two_columns(q).shape == (1, 6)
    tilted = lm.quat_mul(q, lm.quat_from_angle_axis(torch.tensor([0.3]), torch.tensor([[1.0, 0.0, 0.0]])))
    torch.testing.assert_close(lm.yaw_quat(tilted), q, atol=1e-6, rtol=0)


def test_slerp_endpoints_and_midpoint():
    a = torch.tensor([[1.0, 0, 0, 0]])
    b = lm.quat_from_angle_axis(torch.tensor([1.0]), torch.tensor([[0.0, 1.0, 0.0]]))
    torch.testing.assert_close(lm.slerp(a, b, torch.tensor([0.0])), a)
    torch.testing.assert_close(lm.slerp(a, b, torch.tensor([1.0])), b, atol=1e-6, rtol=0)
    mid = lm.quat_from_angle_axis(torch.tensor([0.5]), torch.tensor([[0.0, 1.0, 0.0]]))
    torch.testing.assert_close(lm.slerp(a, b, torch.tensor([0.5])), mid, atol=1e-6, rtol=0)
