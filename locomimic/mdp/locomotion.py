"""Terms of velocity-command locomotion: tracking kernels in the yaw frame, gait and posture penalties.

Feet contact is read from the feet's clearance over the terrain (a downward terrain ray under each foot site),
not from contact forces, so the same term works on the plane and on generated terrain.
"""

from __future__ import annotations

import torch

from locomimic.mdp.terrain import TerrainRays
from locomimic.scene import SceneEntityCfg
from locomimic.utils import math as lm

_ROBOT = SceneEntityCfg("robot")

__all__ = [
    "FootContact", "feet_air_time", "feet_slip", "flat_orientation_l2", "joint_deviation_l2", "track_ang_vel_z_exp",
    "track_lin_vel_xy_exp",
]


def track_lin_vel_xy_exp(env, std: float, command_name: str = "base_velocity", entity_cfg: SceneEntityCfg = _ROBOT):
    """``exp(-|v_xy_cmd - v_xy|^2 / std^2)``, both in the base's yaw frame: 1 when tracking is perfect."""
    data = env.scene[entity_cfg.name].data
    cmd = env.command_manager.get_command(command_name)
    err = (cmd[:, :2] - lm.yaw_apply_inverse(data.root_quat_w, data.root_lin_vel_w)[:, :2]).square().sum(-1)
    return torch.exp(-err / std**2)


def track_ang_vel_z_exp(env, std: float, command_name: str = "base_velocity", entity_cfg: SceneEntityCfg = _ROBOT):
    """``exp(-(w_z_cmd - w_z)^2 / std^2)`` with the world yaw rate (the yaw frame's z is the world's)."""
    data = env.scene[entity_cfg.name].data
    cmd = env.command_manager.get_command(command_name)
    err = (cmd[:, 2] - data.root_ang_vel_w[:, 2]).square()
    return torch.exp(-err / std**2)


def flat_orientation_l2(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """Squared xy of gravity in the base frame: 0 upright."""
    return env.scene[entity_cfg.name].data.projected_gravity_b[:, :2].square().sum(-1)


def joint_deviation_l2(env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
    """Squared deviation of the selected joints from the default pose (the posture penalty)."""
    data = env.scene[entity_cfg.name].data
    return (data.joint_pos - data.default_joint_pos)[:, entity_cfg.joint_ids].square().sum(-1)


class FootContact:
    """Which feet touch the ground: ``in_contact(env, contact_height)`` ``[num_envs, F]`` bool is set where a foot
    site is within ``contact_height`` [m] of the terrain right under it (one downward terrain ray per site, so the
    same rule holds on the plane and on generated terrain)."""

    def __init__(self, env, site_names: tuple[str, ...], entity_cfg: SceneEntityCfg, owner: str):
        ids, _ = env.scene[entity_cfg.name].find_sites(site_names)
        if not ids:
            raise ValueError(f"{owner}: site_names {site_names!r} match no site")
        self.site_ids = list(ids)
        self.entity_name = entity_cfg.name
        self.rays = TerrainRays(env, len(ids))
        self._start = torch.zeros(env.num_envs, len(ids), 3, device=env.device)  # the rays' starts, reused

    def in_contact(self, env, contact_height: float) -> torch.Tensor:
        foot_w = env.scene[self.entity_name].data.site_pos_w[:, self.site_ids]  # [N, F, 3]
        self._start.copy_(foot_w)
        self._start[..., 2] += 0.5  # the rays start above the foot
        clearance = foot_w[..., 2] - self.rays.ground_z(self._start)
        return torch.nan_to_num(clearance, nan=1.0) < contact_height


def _ground_groups(params: dict) -> tuple[int, ...]:
    """The geom groups :class:`FootContact`'s rays see (the env's memory estimate counts their BVH)."""
    return (0,)


def _moving(env, command_name: str, threshold: float) -> torch.Tensor:
    """``[num_envs]`` bool: the velocity command asks for more than ``threshold`` (its norm over x, y and yaw rate)."""
    return env.command_manager.get_command(command_name)[:, :3].norm(dim=-1) > threshold


class feet_air_time:
    """Reward steps of at least ``threshold`` seconds (Isaac Lab's biped rule): when a foot lands, it earns
    ``min(air_time, threshold_max) - threshold``; nothing while the command asks to stand (``|cmd| < 0.1``).

    A foot is in contact when its site is within ``contact_height`` [m] of the terrain under it (:class:`FootContact`).
    """

    ray_geom_groups = staticmethod(_ground_groups)

    def __init__(self, cfg, env):
        entity_cfg = cfg.params.get("entity_cfg", _ROBOT)
        self.feet = FootContact(env, cfg.params["site_names"], entity_cfg, "rewards feet_air_time")
        f = len(self.feet.site_ids)
        self.air_time = torch.zeros(env.num_envs, f, device=env.device)
        self.in_contact = torch.ones(env.num_envs, f, dtype=torch.bool, device=env.device)

    def reset(self, env_mask: torch.Tensor) -> None:
        m = env_mask.unsqueeze(-1)
        self.air_time.copy_(torch.where(m, torch.zeros_like(self.air_time), self.air_time))
        self.in_contact.copy_(torch.where(m, torch.ones_like(self.in_contact), self.in_contact))

    def __call__(
        self,
        env,
        site_names: tuple[str, ...],
        threshold: float = 0.4,
        threshold_max: float = 0.5,
        contact_height: float = 0.02,
        command_name: str = "base_velocity",
        entity_cfg: SceneEntityCfg = _ROBOT,
    ) -> torch.Tensor:
        contact = self.feet.in_contact(env, contact_height)
        landing = contact & ~self.in_contact
        earned = ((self.air_time.clamp_max(threshold_max) - threshold) * landing).sum(-1)
        self.air_time.add_(env.step_dt).masked_fill_(contact, 0.0)
        self.in_contact.copy_(contact)
        return earned * _moving(env, command_name, 0.1)


class feet_slip:
    """Penalty on feet sliding: the sum over the feet in contact of their site's squared xy speed [m^2/s^2], while
    the command asks to move by more than ``command_threshold`` (mjlab's ``feet_slip``; contact as in
    :class:`FootContact`), ``[num_envs]``."""

    ray_geom_groups = staticmethod(_ground_groups)

    def __init__(self, cfg, env):
        entity_cfg = cfg.params.get("entity_cfg", _ROBOT)
        self.feet = FootContact(env, cfg.params["site_names"], entity_cfg, "rewards feet_slip")

    def __call__(
        self,
        env,
        site_names: tuple[str, ...],
        contact_height: float = 0.02,
        command_threshold: float = 0.05,
        command_name: str = "base_velocity",
        entity_cfg: SceneEntityCfg = _ROBOT,
    ) -> torch.Tensor:
        contact = self.feet.in_contact(env, contact_height)
        speed_sq = env.scene[entity_cfg.name].data.site_lin_vel_w[:, self.feet.site_ids, :2].square().sum(-1)
        return (speed_sq * contact).sum(-1) * _moving(env, command_name, command_threshold)
