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


COMMAND_NAMES = ("lin_vel_x", "lin_vel_y", "ang_vel_z")
"""The command's columns, in order (the deploy metadata's ``command_layout`` names them)."""


class UniformVelocityCommand(CommandTerm):
    cfg: UniformVelocityCommandCfg

    error_units = {"error_vel_xy": "m/s", "error_vel_yaw": "rad/s"}
    """Units of :meth:`tracking_errors` (``locomimic-eval`` reports them)."""

    def __init__(self, cfg: UniformVelocityCommandCfg, env):
        super().__init__(cfg, env)
        n, dev = self.num_envs, self.device
        self.vel_command_b = torch.zeros(n, 3, device=dev)
        """``(lin_vel_x, lin_vel_y, ang_vel_z)`` per world, base yaw frame, ``[num_envs, 3]``."""
        self.heading_target = torch.zeros(n, device=dev)
        self.is_heading_env = torch.zeros(n, dtype=torch.bool, device=dev)
        self.is_standing_env = torch.zeros(n, dtype=torch.bool, device=dev)
        self.metrics = {"error_vel_xy": torch.zeros(n, device=dev), "error_vel_yaw": torch.zeros(n, device=dev)}
        r = cfg.ranges
        pairs = (r.lin_vel_x, r.lin_vel_y, r.ang_vel_z, r.heading)
        self._low = torch.tensor([lo for lo, _ in pairs], device=dev)  # [4]
        self._span = torch.tensor([hi - lo for lo, hi in pairs], device=dev)  # [4]

    @property
    def command(self) -> torch.Tensor:
        return self.vel_command_b

    def _resample(self, env_mask: torch.Tensor) -> None:
        c = self.cfg
        u = torch.rand(self.num_envs, 6, device=self.device)  # one draw: vx, vy, wz, heading, standing, heading env
        new = self._low + self._span * u[:, :4]  # [N, 4] the three velocities and the heading target
        standing = u[:, 4] < c.rel_standing_envs
        heading = (u[:, 5] < c.rel_heading_envs) & c.heading_command
        new[:, :3].masked_fill_(standing.unsqueeze(-1), 0.0)
        self.vel_command_b.copy_(torch.where(env_mask.unsqueeze(-1), new[:, :3], self.vel_command_b))
        self.is_standing_env.copy_(torch.where(env_mask, standing, self.is_standing_env))
        self.is_heading_env.copy_(torch.where(env_mask, heading, self.is_heading_env))
        self.heading_target.copy_(torch.where(env_mask, new[:, 3], self.heading_target))

    def _update(self, dt: float) -> None:
        if not self.cfg.heading_command:
            return
        quat = self.env.scene[self.cfg.entity_name].data.root_quat_w
        error = lm.wrap_to_pi(self.heading_target - lm.yaw_from_quat(quat))
        lo, hi = self.cfg.ranges.ang_vel_z
        steer = (self.cfg.heading_control_stiffness * error).clamp(lo, hi)
        steer = torch.where(self.is_standing_env, torch.zeros_like(steer), steer)
        self.vel_command_b[:, 2] = torch.where(self.is_heading_env, steer, self.vel_command_b[:, 2])

    def tracking_errors(self) -> dict[str, torch.Tensor]:
        """Per-world ``[N]``: the xy velocity error in the base's yaw frame [m/s] and the yaw rate error [rad/s]."""
        data = self.env.scene[self.cfg.entity_name].data
        lin_b = lm.yaw_apply_inverse(data.root_quat_w, data.root_lin_vel_w)
        return {
            "error_vel_xy": (self.vel_command_b[:, :2] - lin_b[:, :2]).norm(dim=-1),
            "error_vel_yaw": (self.vel_command_b[:, 2] - data.root_ang_vel_w[:, 2]).abs(),
        }

    def update_metrics(self, ending: torch.Tensor) -> None:
        for key, value in self.tracking_errors().items():
            self.metrics[key].copy_(torch.where(ending, self.metrics[key], value))

    def command_layout(self) -> dict:
        """What a deployment stack fills this command with (the export's ``command_layout``, keyed by the term's
        name): its columns in order and their training ranges. With ``heading_command`` the yaw rate was steered
        to a heading in training; a deployed robot is given the rate itself."""
        r = self.cfg.ranges
        return {
            "type": "velocity", "names": list(COMMAND_NAMES),
            "ranges": [list(r.lin_vel_x), list(r.lin_vel_y), list(r.ang_vel_z)],
            "heading_command": bool(self.cfg.heading_command),
        }  # fmt: skip
