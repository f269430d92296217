"""Contact terms from MuJoCo Warp's contact list: which of an entity's bodies touch something with more than a
force threshold. Read after the step (the last substep's contacts and constraint forces), batched torch over the
contact slots, no host sync. warp is imported when an env builds a term (configs import no simulator)."""

from __future__ import annotations

import torch

from locomimic.scene import SceneEntityCfg
from locomimic.scene.entity import resolve_expr

_ROBOT = SceneEntityCfg("robot")

__all__ = ["BodyContacts", "illegal_contact", "undesired_contacts"]


class BodyContacts:
    """``in_contact()`` ``[num_envs, len(body_names)]`` bool: the body has a contact whose force exceeds ``threshold`` [N]."""

    def __init__(self, env, body_names: tuple[str, ...], entity_name: str, owner: str):
        import warp as wp

        import mujoco_warp as mjw

        self._wp, self._mjw, self._sim = wp, mjw, env.sim
        entity = env.scene[entity_name]
        sel = resolve_expr(body_names, entity.body_names, "body", owner)
        model = env.scene.mj_model
        column = torch.full((model.nbody,), -1, dtype=torch.long)
        for k, i in enumerate(sel):
            column[entity.body_ids[i]] = k
        geom_bodyid = torch.as_tensor(model.geom_bodyid, dtype=torch.long)
        dev = env.device
        self._geom_column = column[geom_bodyid].to(dev)  # [ngeom]: the selected body's column, -1 elsewhere
        self.num_bodies = len(sel)
        d = env.sim.wp_data
        slots = int(d.naconmax)
        with wp.ScopedDevice(env.sim.wp_device):
            self._slot_ids = wp.array(torch.arange(slots, dtype=torch.int32).numpy(), dtype=wp.int32)
            self._force_wp = wp.zeros(slots, dtype=wp.spatial_vector)
        self._force = wp.to_torch(self._force_wp)  # [slots, 6]: force then torque, contact frame
        self._geom = wp.to_torch(d.contact.geom)  # [slots, 2]
        self._world = wp.to_torch(d.contact.worldid)  # [slots]
        self._nacon = wp.to_torch(d.nacon)  # [1]
        self._slot = torch.arange(slots, device=dev)
        self._num_envs = env.num_envs

    def in_contact(self, threshold: float) -> torch.Tensor:
        sim = self._sim
        with self._wp.ScopedDevice(sim.wp_device):
            self._mjw.contact_force(sim.model, sim.wp_data, self._slot_ids, False, self._force_wp)
        live = (self._slot < self._nacon[0]) & (self._force[:, :3].norm(dim=-1) > threshold)  # [slots]
        geom = self._geom.long().clamp_min(0)
        n, b = self._num_envs, self.num_bodies
        out = torch.zeros(n * b + 1, device=self._force.device)  # the last cell takes every slot that counts nowhere
        world = self._world.long().clamp(0, n - 1)
        for side in (0, 1):
            col = self._geom_column[geom[:, side]]
            hit = live & (col >= 0) & (self._geom[:, side] >= 0)
            index = torch.where(hit, world * b + col.clamp_min(0), torch.full_like(world, n * b))
            out.scatter_add_(0, index, torch.ones_like(index, dtype=out.dtype))
        return out[:-1].view(n, b) > 0


class undesired_contacts:
    """Reward term: the number of the selected bodies in contact (force above ``threshold`` [N]), ``[num_envs]``."""

    def __init__(self, cfg, env):
        entity = cfg.params.get("entity_cfg", _ROBOT).name
        self.contacts = BodyContacts(env, cfg.params["body_names"], entity, "rewards undesired_contacts")

    def __call__(self, env, body_names: tuple[str, ...], threshold: float = 1.0, entity_cfg: SceneEntityCfg = _ROBOT):
        return self.contacts.in_contact(threshold).float().sum(-1)


class illegal_contact:
    """Termination term: any of the selected bodies in contact (force above ``threshold`` [N]), ``[num_envs]`` bool."""

    def __init__(self, cfg, env):
        entity = cfg.params.get("entity_cfg", _ROBOT).name
        self.contacts = BodyContacts(env, cfg.params["body_names"], entity, "terminations illegal_contact")

    def __call__(self, env, body_names: tuple[str, ...], threshold: float = 1.0, entity_cfg: SceneEntityCfg = _ROBOT):
        return self.contacts.in_contact(threshold).any(-1)
