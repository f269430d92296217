"""Batched state views of an entity (:class:`EntityData`), made by ``Entity.bind`` once the simulation exists.

All quantities are ``[num_envs, ...]`` torch tensors computed from the simulator's zero-copy
views; suffix ``_w`` is the world frame, ``_b`` the entity's root (base) frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from locomimic.utils import math as lm

if TYPE_CHECKING:
    from locomimic.scene.entity import Entity


def as_index(ids: list[int], device) -> slice | torch.Tensor:
    """Consecutive ids as a ``slice`` (indexing with it is a free view, not a gather kernel), others
    as a long tensor."""
    if ids and ids == list(range(ids[0], ids[0] + len(ids))):
        return slice(ids[0], ids[0] + len(ids))
    return torch.tensor(ids, dtype=torch.long, device=device)


def _roots(roots: list[int], device) -> slice | torch.Tensor:
    """Index of the subtree com that ``cvel`` of each body refers to: one root (an entity is one
    kinematic tree) as a length-1 slice that broadcasts over the bodies (no gather)."""
    return slice(roots[0], roots[0] + 1) if len(set(roots)) == 1 else as_index(roots, device)


class EntityData:
    """Batched state of one entity, read from the simulator views (always current, never cached).

    Quantities over consecutive bodies / joints are views of the simulator buffers: treat them as
    read-only and ``clone()`` what must outlive the next step.
    """

    def __init__(self, entity: Entity, sim):
        dev = sim.device
        self._sim = sim
        self._d = sim.data
        self.entity = entity
        self.num_envs = sim.num_envs
        self.body_ids = as_index(entity.body_ids, dev)
        self.joint_qpos_adr = as_index(entity.joint_qpos_adr, dev)
        self.joint_dof_adr = as_index(entity.joint_dof_adr, dev)
        self.actuator_ids = as_index(entity.actuator_ids, dev)
        self.actuator_joint_ids = as_index(entity.actuator_joint_ids, dev)
        self.site_ids = as_index(entity.site_ids, dev)
        model = sim.mj_model
        self.root_subtree = int(model.body_rootid[entity.root_body_id])
        self._body_roots = _roots(model.body_rootid[entity.body_ids].tolist(), dev)
        site_bodies = model.site_bodyid[entity.site_ids].tolist()
        self._site_bodies = as_index(site_bodies, dev)
        self._site_roots = _roots(model.body_rootid[site_bodies].tolist(), dev)
        n = self.num_envs
        self.default_joint_pos = torch.tensor(entity.default_joint_pos_list, device=dev).repeat(n, 1)
        # [N, J] joint encoder calibration error [rad]: an encoder reads ``joint_pos + encoder_bias``.
        # Zero unless an event sets it; the true pose (physics, default_joint_pos, the critic) never includes it.
        self.encoder_bias = torch.zeros_like(self.default_joint_pos)
        self.default_joint_vel = torch.tensor(entity.default_joint_vel_list, device=dev).repeat(n, 1)
        self.soft_joint_pos_limits = torch.tensor(entity.soft_joint_pos_limits_list, device=dev).repeat(n, 1, 1)
        init = entity.cfg.init_state
        self.default_root_pos = torch.tensor(init.pos, device=dev, dtype=torch.float32).repeat(n, 1)
        self.default_root_quat = torch.tensor(init.rot, device=dev, dtype=torch.float32).repeat(n, 1)
        self.gravity_dir_w = lm.normalize(torch.tensor(model.opt.gravity, device=dev, dtype=torch.float32)).repeat(n, 1)
        if entity.is_floating:
            a, v = entity.root_qpos_adr, entity.root_dof_adr
            self._root_qpos = slice(a, a + 7)
            self._root_qvel = slice(v, v + 6)

    # ------------------------------------------------------------------ root
    @property
    def root_pos_w(self) -> torch.Tensor:  # [N, 3]
        return self._d.xpos[:, self.entity.root_body_id]

    @property
    def root_quat_w(self) -> torch.Tensor:  # [N, 4] wxyz
        return self._d.xquat[:, self.entity.root_body_id]

    @property
    def root_lin_vel_w(self) -> torch.Tensor:  # [N, 3]
        if self.entity.is_floating:
            return self._d.qvel[:, self._root_qvel][:, :3]
        return self.body_lin_vel_w[:, 0]

    @property
    def root_ang_vel_w(self) -> torch.Tensor:  # [N, 3]
        if self.entity.is_floating:  # MuJoCo's free joint angular velocity is in the body frame
            return lm.quat_apply(self.root_quat_w, self._d.qvel[:, self._root_qvel][:, 3:])
        return self.body_ang_vel_w[:, 0]

    @property
    def root_lin_vel_b(self) -> torch.Tensor:
        return lm.quat_apply_inverse(self.root_quat_w, self.root_lin_vel_w)

    @property
    def root_ang_vel_b(self) -> torch.Tensor:
        if self.entity.is_floating:
            return self._d.qvel[:, self._root_qvel][:, 3:]
        return lm.quat_apply_inverse(self.root_quat_w, self.root_ang_vel_w)

    @property
    def projected_gravity_b(self) -> torch.Tensor:
        return lm.quat_apply_inverse(self.root_quat_w, self.gravity_dir_w)

    # ------------------------------------------------------------------ bodies
    @property
    def body_pos_w(self) -> torch.Tensor:  # [N, B, 3]
        return self._d.xpos[:, self.body_ids]

    @property
    def body_quat_w(self) -> torch.Tensor:  # [N, B, 4]
        return self._d.xquat[:, self.body_ids]

    @property
    def body_ang_vel_w(self) -> torch.Tensor:  # [N, B, 3]
        return self._d.cvel[:, self.body_ids, :3]

    @property
    def body_lin_vel_w(self) -> torch.Tensor:  # [N, B, 3]
        # cvel's linear part is the velocity of the point at the subtree com of the body's root
        cvel = self._d.cvel[:, self.body_ids]
        offset = self.body_pos_w - self._d.subtree_com[:, self._body_roots]
        return cvel[..., 3:] + torch.cross(cvel[..., :3], offset, dim=-1)

    @property
    def site_pos_w(self) -> torch.Tensor:  # [N, S, 3]
        return self._d.site_xpos[:, self.site_ids]

    @property
    def site_mat_w(self) -> torch.Tensor:  # [N, S, 3, 3], columns are the site axes in the world frame
        return self._d.site_xmat[:, self.site_ids]

    @property
    def site_lin_vel_w(self) -> torch.Tensor:  # [N, S, 3]
        """Linear velocity of each site's point (what a velocimeter there measures, before rotating)."""
        cvel = self._d.cvel[:, self._site_bodies]
        offset = self.site_pos_w - self._d.subtree_com[:, self._site_roots]
        return cvel[..., 3:] + torch.cross(cvel[..., :3], offset, dim=-1)

    # ------------------------------------------------------------------ joints
    @property
    def joint_pos(self) -> torch.Tensor:  # [N, J]
        return self._d.qpos[:, self.joint_qpos_adr]

    @property
    def joint_vel(self) -> torch.Tensor:  # [N, J]
        return self._d.qvel[:, self.joint_dof_adr]

    @property
    def joint_acc(self) -> torch.Tensor:
        return self._d.qacc[:, self.joint_dof_adr]

    @property
    def applied_torque(self) -> torch.Tensor:  # [N, J]
        """The actuators' generalized force on each joint [N m or N] (``qfrc_actuator`` at its dof)."""
        return self._d.qfrc_actuator[:, self.joint_dof_adr]

    @property
    def actuator_force(self) -> torch.Tensor:  # [N, A]
        return self._d.actuator_force[:, self.actuator_ids]

    # ------------------------------------------------------------------ writes (masked, no host sync)
    def write_root_state(
        self,
        pos_w: torch.Tensor,
        quat_w: torch.Tensor,
        lin_vel_w: torch.Tensor | None = None,
        ang_vel_w: torch.Tensor | None = None,
        env_mask: torch.Tensor | None = None,
    ) -> None:
        """Set the floating base pose (and velocity) of the worlds in ``env_mask`` (all when None)."""
        if not self.entity.is_floating:
            raise ValueError(f"entity {self.entity.name!r} has no floating base")
        qpos, qvel = self._d.qpos, self._d.qvel
        m = torch.ones(self.num_envs, 1, dtype=torch.bool, device=qpos.device) if env_mask is None else env_mask.unsqueeze(-1)
        new_pose = torch.cat((pos_w, lm.normalize(quat_w)), dim=-1)
        qpos[:, self._root_qpos] = torch.where(m, new_pose, qpos[:, self._root_qpos])
        if lin_vel_w is not None and ang_vel_w is not None:
            new_vel = torch.cat((lin_vel_w, lm.quat_apply_inverse(quat_w, ang_vel_w)), dim=-1)
            qvel[:, self._root_qvel] = torch.where(m, new_vel, qvel[:, self._root_qvel])

    def write_joint_state(
        self, joint_pos: torch.Tensor, joint_vel: torch.Tensor | None = None, env_mask: torch.Tensor | None = None
    ) -> None:
        qpos, qvel = self._d.qpos, self._d.qvel
        m = torch.ones(self.num_envs, 1, dtype=torch.bool, device=qpos.device) if env_mask is None else env_mask.unsqueeze(-1)
        qpos[:, self.joint_qpos_adr] = torch.where(m, joint_pos, qpos[:, self.joint_qpos_adr])
        if joint_vel is not None:
            qvel[:, self.joint_dof_adr] = torch.where(m, joint_vel, qvel[:, self.joint_dof_adr])
