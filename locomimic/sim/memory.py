"""The bytes a world of one model takes on the device, estimated before ``num_envs`` of them are allocated.

Per world, three parts (measured with warp's CPU allocator on Cartpole and the G1; docs/reliability.md):

- ``mjw.Data``: counted, not modelled. :func:`data_bytes_per_world` makes the data of 1 and of 2 worlds
  on the CPU (well under a MB, a few ms) and takes the difference of their arrays' bytes: every array
  mujoco_warp sizes by the world count (state, contacts ``nconmax``, constraint rows ``njmax``, the dense
  constraint Jacobian, sensors ...), exact for the installed mujoco_warp (G1 tracking: 110 kB a world).
- the scratch of a physics substep: ``mjw.step`` allocates the solver's and the integrator's work arrays
  on every call, and a captured graph keeps each substep's own, so the physics graph of ``decimation``
  substeps holds ``decimation`` copies. :func:`scratch_bytes_per_world` is a formula of the model's sizes,
  within +10% (G1: 36.4 kB estimated, 33.1 kB allocated) to +17% (Cartpole: 1.45 / 1.24 kB).
- per-world copies of randomized model fields (:meth:`Simulation.expand_model_fields`), counted at
  MuJoCo's float64 (warp's are float32: an over-estimate, and small).

Beside the sim, the env's ray terms (``locomimic.mdp.TerrainRays``) keep one ``mujoco_warp`` render context per set
of geom groups, whose scene BVH spans every world: :func:`ray_bytes_per_world` is its formula, checked against
warp's allocation tracker (``wp.ScopedMemoryTracker``, which sees the BVH's native nodes too) on the CPU.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import mujoco
import warp as wp

from locomimic.sim.simulation import Simulation, SimulationCfg, mjw


def _array_bytes(obj, seen: set[int]) -> int:
    """Bytes of every warp array reachable from ``obj`` (mjw.Data and its nested dataclasses)."""
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, wp.array):
        return int(obj.capacity or 0)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return sum(_array_bytes(getattr(obj, f.name), seen) for f in dataclasses.fields(obj))
    if isinstance(obj, (list, tuple)):
        return sum(_array_bytes(v, seen) for v in obj)
    return 0


def data_bytes_per_world(mj_model: mujoco.MjModel, mj_data: mujoco.MjData, cfg: SimulationCfg) -> int:
    """Bytes of ``mjw.Data`` that one more world adds, with the contact and constraint buffers that
    :class:`Simulation` gives it (``cfg``): the data of 2 worlds minus that of 1, made on the CPU."""
    nconmax, njmax = Simulation._buffer_sizes(mj_model, cfg)
    sizes, nnz = [], None
    with wp.ScopedDevice("cpu"):
        for nworld in (1, 2):  # the second reuses the first's Jacobian size (mujoco_warp's estimate of it is a
            # Python loop over geom pairs: 0.75 s for the rough terrain's 2191 geoms)
            data = mjw.put_data(mj_model, mj_data, nworld=nworld, nconmax=nconmax, njmax=njmax, njmax_nnz=nnz)
            sizes.append(_array_bytes(data, set()))
            nnz = int(data.njmax_nnz)
            del data
    return sizes[1] - sizes[0]


def scratch_bytes_per_world(mj_model: mujoco.MjModel, cfg: SimulationCfg) -> int:
    """Bytes of the work arrays one ``mjw.step`` allocates for a world: the Newton Hessian and its factor
    (``nv_pad^2`` each, padded as mujoco_warp pads), the dense inertia factor (``nv^2``), per-row solver
    arrays (``njmax``), the implicit integrator's copies of the sparse inertia (``nM``) and a dozen
    ``nv_pad`` vectors; float32."""
    nv = int(mj_model.nv)
    _, njmax = Simulation._buffer_sizes(mj_model, cfg)
    nv_pad = -(-(nv + 1) // 16) * 16 if nv > 32 else -(-nv // 4) * 4
    return 4 * (2 * nv_pad * nv_pad + nv * nv + 8 * njmax + 2 * int(mj_model.nM) + 12 * nv_pad)


def sim_bytes_per_world(mj_model: mujoco.MjModel, mj_data: mujoco.MjData, cfg: SimulationCfg, substeps: int,
                        model_fields: Iterable[str] = ()) -> int:
    """Bytes a world of :class:`Simulation` takes: its data, the scratch of ``substeps`` captured physics
    substeps (one when the substeps are not captured) and its copies of ``model_fields``.

    Sets the model's physics options from ``cfg`` first, as :class:`Simulation` does (the solver decides
    the Newton arrays)."""
    Simulation._configure_options(mj_model, cfg)
    fields = sum(getattr(mj_model, name).nbytes for name in dict.fromkeys(model_fields) if hasattr(mj_model, name))
    copies = substeps if cfg.use_graph else 1
    return data_bytes_per_world(mj_model, mj_data, cfg) + copies * scratch_bytes_per_world(mj_model, cfg) + fields


RAY_BYTES_PER_GEOM = 12 + 12 + 4 + 4 + 2 * (2 * 16 + 3 * 4)
"""Bytes a world adds per geom a ray context sees: its bounds (``lower``, ``upper``: vec3) and BVH group (int), the
BVH's primitive index (int) and its two nodes (``2 n - 1`` of them for ``n`` items: lower and upper packed halves of
16 bytes, and up to three ints each: the parent, and on CUDA the child counts and ranges of the build)."""
RAY_BYTES_PER_CONTEXT_WORLD = 4 + 8 + 12
"""A context's per-world arrays besides the geoms': the BVH group root (int), the segmentation (one vec2i) and the
anti-aliasing accumulator (one vec3) of a camera-less context."""


def ray_bytes_per_world(mj_model: mujoco.MjModel, geom_groups: Iterable[int]) -> int:
    """Bytes one world adds to a camera-less ray context over the geoms of ``geom_groups`` (its share of the scene
    BVH, see :data:`RAY_BYTES_PER_GEOM`). What the context holds once for all worlds (a height field's or a mesh's
    own BVH) is not per world and not counted."""
    groups = set(int(g) for g in geom_groups)
    n = sum(1 for g in mj_model.geom_group if int(g) in groups)
    return RAY_BYTES_PER_GEOM * n + RAY_BYTES_PER_CONTEXT_WORLD
