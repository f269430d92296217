"""Tracking observations: the reference anchor seen from the robot's anchor, and the robot's bodies.

Orientations are given as the first two columns of the rotation matrix (6 numbers, continuous,
unlike a quaternion's sign), flattened row by row: ``(R00, R01, R10, R11, R20, R21)``.
"""

from __future__ import annotations

import torch

from locomimic.tasks.tracking.mdp.commands import MotionCommand
from locomimic.utils import math as lm

__all__ = ["motion_anchor_ori_b", "motion_anchor_pos_b", "robot_body_ori_b", "robot_body_pos_b"]


def _command(env, command_name: str) -> MotionCommand:
    return env.command_manager.get_term(command_name)


def _motion_anchor_b(cmd: MotionCommand) -> tuple[torch.Tensor, torch.Tensor]:
    """The reference anchor's pose in the robot's anchor frame: ``[N, 3]`` and ``[N, 4]``."""
    return lm.subtract_frame_transforms(
        cmd.robot_anchor_pos_w, cmd.robot_anchor_quat_w, cmd.anchor_pos_w, cmd.anchor_quat_w
    )


def motion_anchor_pos_b(env, command_name: str) -> torch.Tensor:
    """Reference anchor position in the robot's anchor frame, ``[N, 3]``."""
    return _motion_anchor_b(_command(env, command_name))[0]


def motion_anchor_ori_b(env, command_name: str) -> torch.Tensor:
    """Reference anchor orientation in the robot's anchor frame, 6-D, ``[N, 6]``."""
    return lm.matrix_first_two_columns(_motion_anchor_b(_command(env, command_name))[1])


def _robot_bodies_b(cmd: MotionCommand) -> tuple[torch.Tensor, torch.Tensor]:
    """The robot's tracked bodies in its own anchor frame: ``[N, B, 3]`` and ``[N, B, 4]``."""
    body_pos, body_quat = cmd.robot_body_pos_w, cmd.robot_body_quat_w
    num_bodies = body_pos.shape[1]
    anchor_pos = cmd.robot_anchor_pos_w.unsqueeze(1).expand(-1, num_bodies, -1)
    anchor_quat = cmd.robot_anchor_quat_w.unsqueeze(1).expand(-1, num_bodies, -1)
    return lm.subtract_frame_transforms(anchor_pos, anchor_quat, body_pos, body_quat)


def robot_body_pos_b(env, command_name: str) -> torch.Tensor:
    """Tracked body positions in the robot's anchor frame, ``[N, B * 3]`` (privileged: critic)."""
    pos, _ = _robot_bodies_b(_command(env, command_name))
    return pos.reshape(env.num_envs, -1)


def robot_body_ori_b(env, command_name: str) -> torch.Tensor:
    """Tracked body orientations in the robot's anchor frame, 6-D, ``[N, B * 6]`` (privileged: critic)."""
    _, quat = _robot_bodies_b(_command(env, command_name))
    return lm.matrix_first_two_columns(quat).reshape(env.num_envs, -1)
