"""Termination terms: ``f(env, **params) -> [num_envs] bool``."""

from __future__ import annotations

import torch

from locomimic.scene import SceneEntityCfg

_ROBOT = SceneEntityCfg("robot")

__all__ = ["bad_orientation", "joint_pos_out_of_bounds", "root_height_below", "time_out"]


def time_out(env) -> torch.Tensor:
    return env.episode_length_buf >= env.max_episode_length


def root_height_below(env, minimum_height: float, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.root_pos_w[:, 2] < minimum_height


def bad_orientation(env, limit_angle: float, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """The base tilts more than ``limit_angle`` [rad] from upright."""
    g = env.scene[entity_cfg.name].data.projected_gravity_b
    return torch.acos((-g[:, 2]).clamp(-1.0, 1.0)) > limit_angle


def joint_pos_out_of_bounds(env, bounds: tuple[float, float], entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    q = env.scene[entity_cfg.name].data.joint_pos[:, entity_cfg.joint_ids]
    return ((q < bounds[0]) | (q > bounds[1])).any(-1)


