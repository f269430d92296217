"""Observation terms: ``f(env, **params) -> [num_envs, ...]``."""

from __future__ import annotations

import torch

from locomimic.scene import SceneEntityCfg

_ROBOT = SceneEntityCfg("robot")

__all__ = [
    "base_ang_vel", "base_lin_vel", "generated_commands", "joint_pos", "joint_pos_rel", "joint_vel_rel",
    "last_action", "projected_gravity", "root_height",
]


def base_lin_vel(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.root_lin_vel_b


def base_ang_vel(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.root_ang_vel_b


def projected_gravity(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.projected_gravity_b


def root_height(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.root_pos_w[:, 2:3]


def joint_pos(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.joint_pos[:, entity_cfg.joint_ids]


def joint_pos_rel(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """Joint positions minus the default pose, ``[num_envs, num_joints]``."""
    data = env.scene[entity_cfg.name].data
    return (data.joint_pos - data.default_joint_pos)[:, entity_cfg.joint_ids]


def joint_vel_rel(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    data = env.scene[entity_cfg.name].data
    return (data.joint_vel - data.default_joint_vel)[:, entity_cfg.joint_ids]


def last_action(env) -> torch.Tensor:
    return env.action_manager.action


def generated_commands(env, command_name: str) -> torch.Tensor:
    return env.command_manager.get_command(command_name)
