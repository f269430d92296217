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
    "feet_air_time", "flat_orientation_l2", "joint_deviation_l2", "track_ang_vel_z_exp", "track_lin_vel_xy_exp",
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


class feet_air_time:
    """Reward steps of at least ``threshold`` seconds (Isaac Lab's biped rule): when a foot lands, it earns
    ``min(air_time, threshold_max) - threshold``; nothing while the command asks to stand (``|cmd| < 0.1``).

    A foot is in contact when its site is within ``contact_height`` [m] of the terrain under it.
    """

    def __init__(self, cfg, env):
        entity_cfg = cfg.params.get("entity_cfg", _ROBOT)
        ids, _ = env.scene[entity_cfg.name].find_sites(cfg.params["site_names"])
        if not ids:
            raise ValueError(f"feet_air_time: site_names {cfg.params['site_names']!r} match no site")
        self._sites = list(ids)
        self.rays = TerrainRays(env, len(ids))
        self.air_time = torch.zeros(env.num_envs, len(ids), device=env.device)
        self.in_contact = torch.ones(env.num_envs, len(ids), dtype=torch.bool, device=env.device)

    def reset(self, env_mask: torch.Tensor) -> None:
        m = env_mask.unsqueeze(-1)
        self.air_time.copy_(torch.where(m, torch.zeros_like(self.air_time), self.air_time))
        self.in_contact.copy_(torch.where(m, torch.ones_like(self.in_contact), self.in_contact))

    def contact(self, env, entity_cfg: SceneEntityCfg, contact_height: float) -> torch.Tensor:
        foot_w = env.scene[entity_cfg.name].data.site_pos_w[:, self._sites]  # [N, F, 3]
        start = foot_w.clone()
        start[..., 2] += 0.5  # the rays start above the foot
        clearance = foot_w[..., 2] - self.rays.ground_z(start)
        return torch.nan_to_num(clearance, nan=1.0) < contact_height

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
        contact = self.contact(env, entity_cfg, contact_height)
        landing = contact & ~self.in_contact
        earned = ((self.air_time.clamp_max(threshold_max) - threshold) * landing).sum(-1)
        self.air_time.copy_(torch.where(contact, torch.zeros_like(self.air_time), self.air_time + env.step_dt))
        self.in_contact.copy_(contact)
        moving = env.command_manager.get_command(command_name)[:, :3].norm(dim=-1) > 0.1
        return earned * moving
