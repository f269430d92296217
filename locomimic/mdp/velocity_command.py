"""The velocity command: per-world ``(lin_vel_x, lin_vel_y, ang_vel_z)`` in the base's yaw frame, resampled on an
interval; a share of the worlds is told to stand, and (``heading_command``) the yaw rate may be steered towards a
sampled heading. Isaac Lab's and mjlab's ``UniformVelocityCommand`` are the model."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch

from locomimic.managers.command_manager import CommandTerm
from locomimic.managers.manager_term_config import CommandTermCfg
from locomimic.utils import math as lm
from locomimic.utils.validation import between, non_negative, ordered_pair

__all__ = ["UniformVelocityCommand", "UniformVelocityCommandCfg", "VelocityRangesCfg"]


@dataclass(kw_only=True)
class VelocityRangesCfg:
    lin_vel_x: tuple[float, float] = field(default=(-1.0, 1.0), metadata=ordered_pair())
    """Forward velocity [m/s], base yaw frame."""
    lin_vel_y: tuple[float, float] = field(default=(-0.5, 0.5), metadata=ordered_pair())
    """Sideways velocity [m/s], base yaw frame."""
    ang_vel_z: tuple[float, float] = field(default=(-1.0, 1.0), metadata=ordered_pair())
    """Yaw rate [rad/s] (with ``heading_command``: the clip of the steered rate)."""
    heading: tuple[float, float] = field(default=(-math.pi, math.pi), metadata=ordered_pair())
    """Target heading [rad] of the heading-steered worlds, world frame."""


@dataclass(kw_only=True)
class UniformVelocityCommandCfg(CommandTermCfg):
    class_type: type = field(default_factory=lambda: UniformVelocityCommand)
    """The command term class."""
    resampling_time_range: tuple[float, float] = field(default=(10.0, 10.0), metadata=ordered_pair(low=0))
    """Seconds between two samples of a world's command, uniform in this range."""
    entity_name: str = "robot"
    """The entity whose base the command is for."""
    ranges: VelocityRangesCfg = field(default_factory=VelocityRangesCfg)
    """Uniform sampling ranges."""
    rel_standing_envs: float = field(default=0.02, metadata=between(0.0, 1.0))
    """Share of the worlds that, at each sample, are told to stand (all three zero)."""
    heading_command: bool = False
    """Steer the yaw rate towards a sampled heading instead of sampling the rate (``rel_heading_envs`` of the worlds)."""
    rel_heading_envs: float = field(default=1.0, metadata=between(0.0, 1.0))
    """With ``heading_command``: share of the worlds that are heading-steered."""
    heading_control_stiffness: float = field(default=0.5, metadata=non_negative())
    """Yaw rate [rad/s] per radian of heading error."""


def heading_w(quat_w: torch.Tensor) -> torch.Tensor:
    """Yaw [rad] of the body's x axis in the world's xy plane, ``[N]`` (``quat_w`` wxyz ``[N, 4]``)."""
    w, x, y, z = quat_w.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class UniformVelocityCommand(CommandTerm):
    cfg: UniformVelocityCommandCfg

    def __init__(self, cfg: UniformVelocityCommandCfg, env):
        super().__init__(cfg, env)
        n, dev = self.num_envs, self.device
        self.vel_command_b = torch.zeros(n, 3, device=dev)
        """``(lin_vel_x, lin_vel_y, ang_vel_z)`` per world, base yaw frame, ``[num_envs, 3]``."""
        self.heading_target = torch.zeros(n, device=dev)
        self.is_heading_env = torch.zeros(n, dtype=torch.bool, device=dev)
        self.is_standing_env = torch.zeros(n, dtype=torch.bool, device=dev)
        self.metrics = {"error_vel_xy": torch.zeros(n, device=dev), "error_vel_yaw": torch.zeros(n, device=dev)}

    @property
    def command(self) -> torch.Tensor:
        return self.vel_command_b

    def _uniform(self, pair: tuple[float, float]) -> torch.Tensor:
        return torch.rand(self.num_envs, device=self.device) * (pair[1] - pair[0]) + pair[0]

    def _resample(self, env_mask: torch.Tensor) -> None:
        r, c = self.cfg.ranges, self.cfg
        new = torch.stack([self._uniform(r.lin_vel_x), self._uniform(r.lin_vel_y), self._uniform(r.ang_vel_z)], dim=-1)
        standing = torch.rand(self.num_envs, device=self.device) < c.rel_standing_envs
        heading = c.heading_command & (torch.rand(self.num_envs, device=self.device) < c.rel_heading_envs)
        new = torch.where(standing.unsqueeze(-1), torch.zeros_like(new), new)
        m = env_mask.unsqueeze(-1)
        self.vel_command_b.copy_(torch.where(m, new, self.vel_command_b))
        self.is_standing_env.copy_(torch.where(env_mask, standing, self.is_standing_env))
        self.is_heading_env.copy_(torch.where(env_mask, heading, self.is_heading_env))
        self.heading_target.copy_(torch.where(env_mask, self._uniform(r.heading), self.heading_target))

    def _update(self, dt: float) -> None:
        if not self.cfg.heading_command:
            return
        quat = self.env.scene[self.cfg.entity_name].data.root_quat_w
        error = lm.wrap_to_pi(self.heading_target - heading_w(quat))
        lo, hi = self.cfg.ranges.ang_vel_z
        steer = (self.cfg.heading_control_stiffness * error).clamp(lo, hi)
        steer = torch.where(self.is_standing_env, torch.zeros_like(steer), steer)
        self.vel_command_b[:, 2] = torch.where(self.is_heading_env, steer, self.vel_command_b[:, 2])

    def update_metrics(self, ending: torch.Tensor) -> None:
        data = self.env.scene[self.cfg.entity_name].data
        yaw_q = lm.yaw_quat(data.root_quat_w)
        lin_b = lm.quat_apply_inverse(yaw_q, data.root_lin_vel_w)
        xy = (self.vel_command_b[:, :2] - lin_b[:, :2]).norm(dim=-1)
        yaw = (self.vel_command_b[:, 2] - data.root_ang_vel_w[:, 2]).abs()
        self.metrics["error_vel_xy"].copy_(torch.where(ending, self.metrics["error_vel_xy"], xy))
        self.metrics["error_vel_yaw"].copy_(torch.where(ending, self.metrics["error_vel_yaw"], yaw))
