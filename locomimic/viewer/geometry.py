"""Triangle meshes of a compiled ``MjModel``'s visible geoms, for viewers that draw them themselves (viser).

Each geom becomes a mesh in its own frame (primitives through ``trimesh.creation``, mesh geoms from
``mesh_vert`` / ``mesh_face``, height fields from ``hfield_data``). Geoms that move are merged per
``(body, colour)`` into one mesh in the body's frame, so a viewer poses one mesh per body and colour from
``xpos`` / ``xquat`` instead of one per geom; geoms welded to the world (the terrain) are posed once.
Planes are not meshes: a viewer draws them as its own ground grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

VISIBLE_GROUPS = (0, 1, 2)
"""Geom groups drawn, as MuJoCo's viewers draw them by default (the G1's collision geoms are group 3)."""
PRIMITIVE_DETAIL = 2
"""Icosphere subdivisions of spheres, ellipsoids and capsule ends (320 triangles a sphere)."""


@dataclass
class BodyMesh:
    """The geoms of one colour on one moving body, merged in the body's frame."""

    body_id: int
    vertices: np.ndarray  # [V, 3] float32, body frame
    faces: np.ndarray  # [F, 3] int32
    rgba: tuple[float, float, float, float]


@dataclass
class StaticMesh:
    """One geom welded to the world, posed in the world frame."""

    name: str
    vertices: np.ndarray  # [V, 3] float32, world frame
    faces: np.ndarray  # [F, 3] int32
    rgba: tuple[float, float, float, float]


@dataclass
class Plane:
    """A plane geom: the ground a viewer draws as a grid (``half_size`` 0: infinite)."""

    pos: np.ndarray  # [3]
    half_size: tuple[float, float]
    rgba: tuple[float, float, float, float]


def geom_rgba(model: mujoco.MjModel, geom: int) -> tuple[float, float, float, float]:
    """The colour MuJoCo draws ``geom`` in: its material's when it has one, else its own."""
    mat = int(model.geom_matid[geom])
    return tuple(round(float(c), 4) for c in (model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]))  # float32 noise off


def is_visible(model: mujoco.MjModel, geom: int) -> bool:
    return int(model.geom_group[geom]) in VISIBLE_GROUPS and geom_rgba(model, geom)[3] > 0.0


def geom_trimesh(model: mujoco.MjModel, geom: int):
    """``geom`` as a ``trimesh.Trimesh`` in its own frame (a plane: None)."""
    import trimesh

    kind, size = mujoco.mjtGeom(int(model.geom_type[geom])), model.geom_size[geom]
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_PLANE:
        return None
    if kind == G.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=PRIMITIVE_DETAIL, radius=size[0])
    if kind == G.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=PRIMITIVE_DETAIL, radius=1.0)
        mesh.apply_scale(size[:3])
        return mesh
    if kind == G.mjGEOM_CAPSULE:  # size: radius, half-length of the cylinder part, along z
        return trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=[16, 16])
    if kind == G.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=24)
    if kind == G.mjGEOM_BOX:
        return trimesh.creation.box(extents=2.0 * size[:3])
    if kind == G.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
        return trimesh.Trimesh(model.mesh_vert[v0:v0 + nv], model.mesh_face[f0:f0 + nf], process=False)
    if kind == G.mjGEOM_HFIELD:
        return hfield_trimesh(model, int(model.geom_dataid[geom]))
    raise ValueError(f"geom {model.geom(geom).name or geom!r}: type {kind.name} is not drawn by the viewer")


def hfield_trimesh(model: mujoco.MjModel, hfield: int):
    """Height field ``hfield``'s top surface: ``nrow x ncol`` samples over ``[-x, x] x [-y, y]``, heights
    ``data * z`` (``hfield_size = (x, y, z, base)``), two triangles per cell."""
    import trimesh

    nrow, ncol = int(model.hfield_nrow[hfield]), int(model.hfield_ncol[hfield])
    sx, sy, sz, _ = model.hfield_size[hfield]
    adr = int(model.hfield_adr[hfield])
    z = model.hfield_data[adr:adr + nrow * ncol].reshape(nrow, ncol) * sz  # row r is y, column c is x
    x, y = np.meshgrid(np.linspace(-sx, sx, ncol), np.linspace(-sy, sy, nrow))
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    idx = np.arange(nrow * ncol).reshape(nrow, ncol)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)])
    return trimesh.Trimesh(vertices, faces, process=False)


def _pose(pos: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """``[4, 4]`` homogeneous transform of a position and a wxyz quaternion."""
    mat = np.eye(4)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat_wxyz, dtype=np.float64))
    mat[:3, :3], mat[:3, 3] = rot.reshape(3, 3), pos
    return mat


def _arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.int32)


def model_meshes(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[list[BodyMesh], list[StaticMesh], list[Plane]]:
    """The visible geoms of ``model``: moving ones merged per ``(body, colour)`` in the body's frame, those welded
    to the world posed by ``data`` (after ``mj_kinematics``), and the planes."""
    import trimesh

    moving: dict[tuple[int, tuple], list] = {}
    static, planes = [], []
    for g in range(model.ngeom):
        if not is_visible(model, g):
            continue
        rgba, body = geom_rgba(model, g), int(model.geom_bodyid[g])
        if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_PLANE:
            planes.append(Plane(data.geom_xpos[g].copy(), tuple(float(s) for s in model.geom_size[g][:2]), rgba))
            continue
        mesh = geom_trimesh(model, g)
        if int(model.body_weldid[body]) == 0:  # fixed to the world: one pose for all time
            world = np.eye(4)
            world[:3, :3], world[:3, 3] = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
            mesh.apply_transform(world)
            static.append(StaticMesh(model.geom(g).name or f"geom{g}", *_arrays(mesh), rgba))
        else:
            mesh.apply_transform(_pose(model.geom_pos[g], model.geom_quat[g]))
            moving.setdefault((body, rgba), []).append(mesh)
    bodies = [BodyMesh(body, *_arrays(trimesh.util.concatenate(parts)), rgba) for (body, rgba), parts in moving.items()]
    return bodies, static, planes
