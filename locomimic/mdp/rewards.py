"""Reward terms: ``f(env, **params) -> [num_envs]``; the manager applies weight and dt."""

from __future__ import annotations

import torch

from locomimic.scene import SceneEntityCfg

_ROBOT = SceneEntityCfg("robot")

__all__ = [
    "action_rate_l2", "action_l2", "is_alive", "is_terminated", "joint_acc_l2", "joint_pos_limits", "joint_torques_l2",
    "joint_vel_l2",
]


def is_alive(env) -> torch.Tensor:
    return (~env.termination_manager.terminated).float()


def is_terminated(env) -> torch.Tensor:
    return env.termination_manager.terminated.float()


def action_rate_l2(env) -> torch.Tensor:
    am = env.action_manager
    return (am.action - am.prev_action).square().sum(-1)


def action_l2(env) -> torch.Tensor:
    return env.action_manager.action.square().sum(-1)


def joint_vel_l2(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.joint_vel[:, entity_cfg.joint_ids].square().sum(-1)


def joint_acc_l2(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """Squared joint accelerations of the last physics substep [rad^2/s^4], summed over the selected joints."""
    return env.scene[entity_cfg.name].data.joint_acc[:, entity_cfg.joint_ids].square().sum(-1)


def joint_torques_l2(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """Squared actuator torques on the selected joints [N^2 m^2], summed (the last physics substep's)."""
    return env.scene[entity_cfg.name].data.applied_torque[:, entity_cfg.joint_ids].square().sum(-1)


def joint_pos_limits(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """Sum over joints of how far each is outside its soft limits (0 inside)."""
    data = env.scene[entity_cfg.name].data
    q = data.joint_pos[:, entity_cfg.joint_ids]
    lim = data.soft_joint_pos_limits[:, entity_cfg.joint_ids]
    below = (lim[..., 0] - q).clamp_min(0.0)
    above = (q - lim[..., 1]).clamp_min(0.0)
    return (below + above).sum(-1)
