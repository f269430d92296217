"""Compose a terrain and named entities into one MjSpec, compile it, and index the result.

Each entity is attached under the prefix ``"<name>/"``; :class:`Entity` strips it again, so task
code names bodies and joints as the robot's MJCF does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco

from locomimic.scene.entity import Entity, EntityCfg, add_pd_actuators, resolve_expr
from locomimic.terrains.terrain_cfg import TerrainGeneratorCfg
from locomimic.utils.validation import at_least, non_negative


@dataclass(kw_only=True)
class TerrainCfg:
    """A ground plane at z = 0 (the geom ``terrain``), or, with ``generator``, a generated grid of tiles (the
    height field geom ``terrain`` and boxes ``terrain_box<k>``, :mod:`locomimic.terrains`)."""

    friction: tuple[float, float, float] = field(default=(1.0, 0.005, 0.0001), metadata=non_negative())
    """Sliding, torsional and rolling friction of the plane."""
    size: tuple[float, float, float] = field(default=(0.0, 0.0, 0.05), metadata=non_negative())
    """Plane half-sizes; 0 means infinite."""
    generator: TerrainGeneratorCfg | None = None
    """Tiles of sub-terrains instead of the plane; each world then stands on a tile (``Scene.terrain_origins``).
    The generator has its own friction (``generator.friction``)."""


@dataclass(kw_only=True)
class SceneCfg:
    num_envs: int = field(default=1, metadata=at_least(1))
    """Number of parallel worlds."""
    entities: dict[str, EntityCfg] = field(default_factory=dict)
    """Entities by name; each is attached under the prefix ``"<name>/"`` and looked up as ``scene[name]``."""
    terrain: TerrainCfg | None = field(default_factory=TerrainCfg)
    """The ground; None: no ground (e.g. Cartpole)."""


@dataclass
class SceneEntityCfg:
    """Names an entity and, optionally, a subset of its bodies/joints by regex; resolved once at start-up."""

    name: str = "robot"
    """The entity's name in ``SceneCfg.entities``."""
    body_names: tuple[str, ...] | None = None
    """Regexes (full match) of the bodies; None: all of them."""
    joint_names: tuple[str, ...] | None = None
    """Regexes (full match) of the joints; None: all of them."""
    body_ids: list[int] | slice = field(default_factory=lambda: slice(None))
    """Set by :meth:`resolve`: indices into the entity's bodies (``slice(None)``: all)."""
    joint_ids: list[int] | slice = field(default_factory=lambda: slice(None))
    """Set by :meth:`resolve`: indices into the entity's joints (``slice(None)``: all)."""

    def resolve(self, scene: Scene) -> SceneEntityCfg:
        entity = scene[self.name]
        if self.body_names is not None:
            self.body_ids = resolve_expr(self.body_names, entity.body_names, "body", f"entity {self.name!r}")
        if self.joint_names is not None:
            self.joint_ids = resolve_expr(self.joint_names, entity.joint_names, "joint", f"entity {self.name!r}")
        return self


def _adopt_options(child: mujoco.MjSpec, parent: mujoco.MjSpec) -> None:
    """Physics options belong to :class:`SimulationCfg`, not to an entity's MJCF: align them before attach."""
    for name in dir(parent.option):
        if name.startswith("_"):
            continue
        value = getattr(parent.option, name)
        if callable(value):
            continue
        try:
            setattr(child.option, name, value)
        except (AttributeError, TypeError):
            pass


class Scene:
    def __init__(self, cfg: SceneCfg):
        self.cfg = cfg
        self.spec = mujoco.MjSpec()
        self.spec.worldbody.add_light(pos=(0, 0, 3), dir=(0, 0, -1), type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        self.terrain = None
        """The :class:`~locomimic.terrains.generator.TerrainGenerator` of a generated terrain, else None."""
        self._terrain_origins = None
        self.ray_contexts: dict = {}
        """``mujoco_warp`` render contexts (the BVHs of ray terms) by geom groups, built by ``mdp.TerrainRays``."""
        if cfg.terrain is not None and cfg.terrain.generator is not None:
            from locomimic.terrains.generator import TerrainGenerator

            self.terrain = TerrainGenerator(cfg.terrain.generator)
            self.terrain.add_to_spec(self.spec)
        elif cfg.terrain is not None:
            self.spec.worldbody.add_geom(
                name="terrain",
                type=mujoco.mjtGeom.mjGEOM_PLANE,
                size=cfg.terrain.size,
                friction=cfg.terrain.friction,
                rgba=(0.35, 0.4, 0.45, 1.0),
            )
        for name, ecfg in cfg.entities.items():
            child = ecfg.spec_fn()
            add_pd_actuators(child, ecfg.actuators, owner=f"entity {name!r}")
            _adopt_options(child, self.spec)
            frame = self.spec.worldbody.add_frame()
            self.spec.attach(child, prefix=f"{name}/", frame=frame)
        self.mj_model = self.spec.compile()
        self.mj_data = mujoco.MjData(self.mj_model)
        self.entities = {name: Entity(name, ecfg, self.mj_model) for name, ecfg in cfg.entities.items()}
        for entity in self.entities.values():
            entity.write_initial_qpos(self.mj_data.qpos)
            if self.terrain is not None and entity.is_floating:
                # on the first tile's surface, not at the world origin (a tile corner, maybe inside a step): the
                # contacts of this state size the simulation's contact buffers
                a = entity.root_qpos_adr
                self.mj_data.qpos[a : a + 3] += self.terrain.tile_origins[0, 0]
        mujoco.mj_forward(self.mj_model, self.mj_data)

    def __getitem__(self, name: str):
        if name not in self.entities:
            raise KeyError(f"scene has no entity {name!r} (entities: {list(self.entities)})")
        return self.entities[name]

    def terrain_origins(self, device):
        """The worlds' tiles and origins (:class:`~locomimic.terrains.origins.TerrainOrigins`), built on first use
        on ``device``; on a plane (or no ground) every world's origin is 0."""
        if self._terrain_origins is None:
            import numpy as np

            from locomimic.terrains.origins import TerrainOrigins

            gen = self.terrain
            tiles = gen.tile_origins if gen is not None else np.zeros((1, 1, 3))
            max_level = gen.cfg.max_init_level if gen is not None else 0
            seed = gen.cfg.seed if gen is not None else 0
            self._terrain_origins = TerrainOrigins(tiles, self.num_envs, device, max_level, seed)
        return self._terrain_origins

    @property
    def num_envs(self) -> int:
        return self.cfg.num_envs



