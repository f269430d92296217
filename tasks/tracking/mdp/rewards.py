"""Tracking rewards (Table 6 of the LocoMimic report): Gaussian kernels of mean squared errors.

Each term is ``exp(-err / std**2)`` with ``err`` the mean over the tracked bodies of a squared error:
squared distance for positions, squared geodesic angle for orientations, squared norm of the
difference for velocities. Positions and orientations of bodies are compared with the *relative*
reference (aligned to the robot's anchor, see :mod:`.commands`); the anchor and the velocities
with the world-frame reference.
"""

from __future__ import annotations

import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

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
    """Number of contacts between two geoms of the entity whose force exceeds ``force_threshold`` [N].

    Reads MuJoCo Warp's contact list of the last physics substep: every contact slot below
    ``nacon`` whose two geoms both belong to the entity is a self-contact; its force (normal and
    friction, from the constraint solver's ``efc_force`` via ``mjw.contact_force``) decides whether
    it counts. Slots are scattered to their world with ``index_add_``: no host sync, any contact count.
    """

    def __init__(self, cfg, env):
        entity = env.scene[cfg.params.get("entity_cfg", SceneEntityCfg("robot")).name]
        sim = env.sim
        self._sim = sim
        self._data = sim.wp_data
        num_slots = int(sim.wp_data.naconmax)
        dev = env.device
        is_entity = torch.zeros(sim.mj_model.ngeom, dtype=torch.bool, device=dev)
        is_entity[torch.tensor(entity.geom_ids, dtype=torch.long, device=dev)] = True
        self._is_entity = is_entity
        with wp.ScopedDevice(sim.wp_device):
            self._slot_ids = wp.array(np.arange(num_slots, dtype=np.int32), dtype=int)
            self._force_wp = wp.zeros(num_slots, dtype=wp.spatial_vector)
        self._force = wp.to_torch(self._force_wp)  # [slots, 6]: force (3) then torque (3), contact frame
        self._geom = wp.to_torch(self._data.contact.geom)  # [slots, 2]
        self._world = wp.to_torch(self._data.contact.worldid)  # [slots]
        self._nacon = wp.to_torch(self._data.nacon)  # [1]
        self._slot = torch.arange(num_slots, device=dev)
        self._count = torch.zeros(env.num_envs, device=dev)

    def __call__(self, env, force_threshold: float = 1.0, entity_cfg: SceneEntityCfg | None = None) -> torch.Tensor:
        with wp.ScopedDevice(self._sim.wp_device):
            mjw.contact_force(self._sim.model, self._data, self._slot_ids, False, self._force_wp)
        geom = self._geom.long()
        # -1 marks a flex contact, never a self-contact; the clamp only keeps the lookup in range
        is_geom = (geom[:, 0] >= 0) & (geom[:, 1] >= 0)
        geom = geom.clamp_min(0)
        own = is_geom & self._is_entity[geom[:, 0]] & self._is_entity[geom[:, 1]]
        hit = (self._slot < self._nacon) & own & (self._force[:, :3].norm(dim=-1) > force_threshold)
        world = self._world.long().clamp(0, env.num_envs - 1)
        self._count.zero_()
        self._count.index_add_(0, world, hit.float())
        return self._count
