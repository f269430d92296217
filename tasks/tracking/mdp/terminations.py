"""Tracking terminations: the robot has left the reference too far to recover.

Every test is a strict ``>``: an error exactly at the threshold does not terminate.
"""

from __future__ import annotations

import torch

from locomimic.tasks.tracking.mdp.commands import MotionCommand
from locomimic.utils import math as lm

__all__ = ["bad_anchor_height", "bad_anchor_ori", "bad_body_height"]


def bad_anchor_height(env, command_name: str, threshold: float) -> torch.Tensor:
    """``|z_ref - z|`` of the anchor above ``threshold`` [m]."""
    cmd: MotionCommand = env.command_manager.get_term(command_name)
    return (cmd.anchor_pos_w[:, 2] - cmd.robot_anchor_pos_w[:, 2]).abs() > threshold


def bad_anchor_ori(env, command_name: str, threshold: float) -> torch.Tensor:
    """Tilt mismatch of the anchors: ``|g_ref,z - g_z|`` of gravity projected into each anchor frame.

    0 for equal tilt, 2 for upright vs upside down; heading does not count. (BeyondMimic's test;
    ``threshold = 0.8`` is about 53 degrees of extra tilt from upright.)
    """
    cmd: MotionCommand = env.command_manager.get_term(command_name)
    down = torch.zeros_like(cmd.anchor_pos_w)
    down[:, 2] = -1.0
    g_ref = lm.quat_apply_inverse(cmd.anchor_quat_w, down)
    g_robot = lm.quat_apply_inverse(cmd.robot_anchor_quat_w, down)
    return (g_ref[:, 2] - g_robot[:, 2]).abs() > threshold


class bad_body_height:
    """``|z_ref - z|`` of any of ``body_names`` (a subset of the command's tracked bodies) above ``threshold``."""

    def __init__(self, cfg, env):
        cmd: MotionCommand = env.command_manager.get_term(cfg.params["command_name"])
        names = cfg.params["body_names"]
        missing = [n for n in names if n not in cmd.body_names]
        if missing:
            raise ValueError(
                f"terminations: bad_body_height bodies {missing} are not tracked (tracked: {cmd.body_names})"
            )
        self._ids = torch.tensor([cmd.body_names.index(n) for n in names], dtype=torch.long, device=env.device)

    def __call__(self, env, command_name: str, threshold: float, body_names: tuple[str, ...]) -> torch.Tensor:
        cmd: MotionCommand = env.command_manager.get_term(command_name)
        dz = cmd.body_pos_w[:, self._ids, 2] - cmd.robot_body_pos_w[:, self._ids, 2]
        return (dz.abs() > threshold).any(-1)
