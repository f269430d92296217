"""Self-contacts counted inside the captured physics substeps (warp kernels over MuJoCo Warp's contact list),
for the :class:`~locomimic.tasks.tracking.mdp.rewards.self_contacts` term. Apart from the rewards so that a
task's config imports no warp: this module is imported when an env with the term is built."""

from __future__ import annotations

import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp


@wp.kernel
def _mark_self_contact_worlds(
    nacon: wp.array(dtype=int),
    geom: wp.array(dtype=wp.vec2i),
    worldid: wp.array(dtype=int),
    force: wp.array(dtype=wp.spatial_vector),
    is_entity: wp.array(dtype=int),
    threshold: wp.array(dtype=float),
    in_contact: wp.array(dtype=int),
):
    """Set ``in_contact[world]`` for every contact slot between two geoms of the entity above the threshold."""
    c = wp.tid()
    if c >= nacon[0]:
        return
    g = geom[c]
    if g[0] < 0 or g[1] < 0:  # a flex contact, never a self-contact
        return
    if is_entity[g[0]] == 0 or is_entity[g[1]] == 0:
        return
    if wp.length(wp.spatial_top(force[c])) > threshold[0]:
        in_contact[worldid[c]] = 1  # every writer stores 1: no atomics needed


@wp.kernel
def _count_substeps_in_contact(in_contact: wp.array(dtype=int), count: wp.array(dtype=int)):
    w = wp.tid()
    count[w] += in_contact[w]
    in_contact[w] = 0


class SelfContactCounter:
    """Per world, the physics substeps with a contact between two of ``geom_ids`` above ``threshold`` [N]
    since :attr:`count` was last zeroed; a substep hook of ``sim`` (warp launches inside its captured graph)."""

    def __init__(self, sim, geom_ids, num_envs: int, threshold: float):
        self._sim = sim
        self._data = sim.wp_data
        self._num_slots = int(sim.wp_data.naconmax)
        is_entity = np.zeros(sim.mj_model.ngeom, dtype=np.int32)
        is_entity[geom_ids] = 1
        with wp.ScopedDevice(sim.wp_device):
            self._slot_ids = wp.array(np.arange(self._num_slots, dtype=np.int32), dtype=int)
            self._force = wp.zeros(self._num_slots, dtype=wp.spatial_vector)  # force (3), torque (3), contact frame
            self._is_entity = wp.array(is_entity, dtype=int)
            self._threshold_wp = wp.array([threshold], dtype=float)
            self._in_contact = wp.zeros(num_envs, dtype=int)
            self._count_wp = wp.zeros(num_envs, dtype=int)
        self.threshold: torch.Tensor = wp.to_torch(self._threshold_wp)
        """[1] the force threshold, read on the device by every substep (write it in place)."""
        self.count: torch.Tensor = wp.to_torch(self._count_wp)
        """[num_envs] substeps in contact since it was last zeroed (zero it in place)."""
        sim.add_substep_hook(self._record_substep)

    def _record_substep(self) -> None:
        d = self._data
        mjw.contact_force(self._sim.model, d, self._slot_ids, False, self._force)
        wp.launch(
            _mark_self_contact_worlds, dim=self._num_slots,
            inputs=[d.nacon, d.contact.geom, d.contact.worldid, self._force, self._is_entity, self._threshold_wp],
            outputs=[self._in_contact],
        )
        wp.launch(
            _count_substeps_in_contact, dim=self.count.shape[0], inputs=[self._in_contact], outputs=[self._count_wp]
        )
