"""Tracking rewards (Table 6 of the LocoMimic report): Gaussian kernels of mean squared errors.

Each term is ``exp(-err / std**2)`` with ``err`` the mean over the tracked bodies of a squared error:
squared distance for positions, squared geodesic angle for orientations, squared norm of the
difference for velocities. Positions and orientations of bodies are compared with the *relative*
reference (aligned to the robot's anchor, see :mod:`.commands`); the anchor and the velocities
with the world-frame reference.
"""

from __future__ import annotations

import torch

from locomimic.scene import SceneEntityCfg
from locomimic.tasks.tracking.mdp.commands import MotionCommand
from locomimic.utils import math as lm

__all__ = [
    "motion_body_ang_vel_exp", "motion_body_lin_vel_exp", "motion_body_ori_exp", "motion_body_pos_exp",
    "motion_anchor_ori_exp", "motion_anchor_pos_exp", "self_contacts",
]


def _command(env, command_name: str) -> MotionCommand:
    return env.command_manager.get_term(command_name)


def motion_anchor_pos_exp(env, command_name: str, std: float) -> torch.Tensor:
    cmd = _command(env, command_name)
    err = (cmd.anchor_pos_w - cmd.robot_anchor_pos_w).square().sum(-1)
    return torch.exp(-err / std**2)


def motion_anchor_ori_exp(env, command_name: str, std: float) -> torch.Tensor:
    cmd = _command(env, command_name)
    err = lm.quat_error_magnitude(cmd.anchor_quat_w, cmd.robot_anchor_quat_w).square()
    return torch.exp(-err / std**2)


def motion_body_pos_exp(env, command_name: str, std: float) -> torch.Tensor:
    cmd = _command(env, command_name)
    err = (cmd.body_pos_relative_w - cmd.robot_body_pos_w).square().sum(-1).mean(-1)
    return torch.exp(-err / std**2)


def motion_body_ori_exp(env, command_name: str, std: float) -> torch.Tensor:
    cmd = _command(env, command_name)
    err = lm.quat_error_magnitude(cmd.body_quat_relative_w, cmd.robot_body_quat_w).square().mean(-1)
    return torch.exp(-err / std**2)


def motion_body_lin_vel_exp(env, command_name: str, std: float) -> torch.Tensor:
    cmd = _command(env, command_name)
    err = (cmd.body_lin_vel_w - cmd.robot_body_lin_vel_w).square().sum(-1).mean(-1)
    return torch.exp(-err / std**2)


def motion_body_ang_vel_exp(env, command_name: str, std: float) -> torch.Tensor:
    cmd = _command(env, command_name)
    err = (cmd.body_ang_vel_w - cmd.robot_body_ang_vel_w).square().sum(-1).mean(-1)
    return torch.exp(-err / std**2)


class self_contacts:
    """Number of physics substeps of the env step with a self-contact above ``force_threshold`` [N].

    As mjlab's tracking task (a contact sensor between the robot's subtree and itself with a force
    history of ``decimation`` substeps, read by its ``self_collision_cost``): a substep counts once
    when a contact between two geoms of the entity has a force norm (normal and friction, contact
    frame) above the threshold, so the term lies in ``[0, decimation]``. mjlab's sensor keeps one
    self-contact per substep (one slot, no reduction) and tests that one; here every self-contact is
    tested, which is the same while at most one is active.

    A substep hook of the simulation (warp launches inside the captured physics graph) reads MuJoCo
    Warp's contact list after every substep (forces from ``mjw.contact_force``) and adds the worlds
    in contact to a per-world counter; the term returns the counter and zeroes it. ``force_threshold``
    is written to the device each call and applies from the next substep on (the env's params are
    fixed, so every substep uses the configured value).
    """

    def __init__(self, cfg, env):
        from locomimic.tasks.tracking.mdp.contacts import SelfContactCounter  # warp: when an env is built

        entity = env.scene[cfg.params.get("entity_cfg", SceneEntityCfg("robot")).name]
        self._counter = SelfContactCounter(env.sim, entity.geom_ids, env.num_envs, cfg.params.get("force_threshold", 10.0))
        self._out = torch.zeros(env.num_envs, device=env.device)

    def reset(self, env_mask: torch.Tensor) -> None:
        self._counter.count.masked_fill_(env_mask, 0)

    def __call__(self, env, force_threshold: float = 10.0, entity_cfg: SceneEntityCfg | None = None) -> torch.Tensor:
        self._out.copy_(self._counter.count)
        self._counter.count.zero_()
        self._counter.threshold.fill_(force_threshold)
        return self._out
