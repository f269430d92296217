"""Tracking events: per-world calibration offsets and the play-only reference ghost."""

from __future__ import annotations

import torch

from locomimic.scene import SceneEntityCfg
from locomimic.tasks.tracking.mdp.commands import MotionCommand

__all__ = ["offset_default_joint_pos", "write_ghost_state"]


def offset_default_joint_pos(
    env,
    env_mask: torch.Tensor,
    position_range: tuple[float, float],
    entity_cfg: SceneEntityCfg = SceneEntityCfg("robot"),
) -> None:
    """Shift each world's default joint positions by a uniform offset (a joint calibration error).

    Run at ``startup``: the action offset and the ``joint_pos`` observation are both relative to
    ``EntityData.default_joint_pos``, so the policy meets a robot whose zero it does not know exactly.
    """
    data = env.scene[entity_cfg.name].data
    lo, hi = position_range
    offset = torch.rand_like(data.default_joint_pos) * (hi - lo) + lo
    data.default_joint_pos.add_(torch.where(env_mask.unsqueeze(-1), offset, torch.zeros_like(offset)))


def write_ghost_state(env, env_mask: torch.Tensor, command_name: str = "motion", ghost_name: str = "ghost") -> None:
    """Pose the ghost entity as the reference (root and joints, at rest).

    The ghost has no collisions and gravity compensation, and is overwritten every env step after
    physics, so it never acts on the robot; it exists to be rendered.
    """
    cmd: MotionCommand = env.command_manager.get_term(command_name)
    ghost = env.scene[ghost_name].data
    zeros = torch.zeros_like(cmd.root_pos_w)
    ghost.write_root_state(cmd.root_pos_w, cmd.root_quat_w, zeros, zeros, env_mask)
    ghost.write_joint_state(cmd.joint_pos, torch.zeros_like(cmd.joint_vel), env_mask)
