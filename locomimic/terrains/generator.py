"""Lay out the tiles of a :class:`TerrainGeneratorCfg` as one height field plus boxes, and add them to an MjSpec.

Tile ``(row, col)`` is centred at ``((row + 0.5) sx - rows sx / 2, (col + 0.5) sy - cols sy / 2)``: the grid is
centred on the world's origin, rows along x (difficulty grows with x), columns along y.
"""

from __future__ import annotations

import mujoco
import numpy as np

from locomimic.terrains.sub_terrains import Tile, lerp, make_tile
from locomimic.terrains.terrain_cfg import TerrainGeneratorCfg

HFIELD_NAME = "terrain"
"""Name of the height field asset and of its geom."""
BOX_PREFIX = "terrain_box"
"""Boxes are the geoms ``terrain_box<k>``."""


class TerrainGenerator:
    """The generated terrain of ``cfg`` (deterministic for ``cfg.seed``)."""

    def __init__(self, cfg: TerrainGeneratorCfg):
        if not cfg.sub_terrains:
            raise ValueError("terrains: TerrainGeneratorCfg.sub_terrains is empty; name at least one tile type")
        self.cfg = cfg
        rng = np.random.default_rng(cfg.seed)
        hs, (sx, sy) = cfg.horizontal_scale, cfg.size
        self.tile_samples = (int(round(sx / hs)), int(round(sy / hs)))
        nx, ny = self.tile_samples
        self.border_samples = nb = int(round(cfg.border_width / hs))
        self.heights = np.zeros((cfg.num_rows * nx + 2 * nb + 1, cfg.num_cols * ny + 2 * nb + 1))
        """The whole height field [m], ``[NX, NY]`` (x index first); sample ``(a, b)`` is at ``x_min + a hs``."""
        self.x_min = -cfg.num_rows * sx / 2 - nb * hs
        self.y_min = -cfg.num_cols * sy / 2 - nb * hs
        self.tile_types = self._column_types()
        """Name of each column's sub-terrain type, ``[num_cols]``."""
        self.tile_origins = np.zeros((cfg.num_rows, cfg.num_cols, 3))
        """Where a world standing on tile ``(row, col)`` has its origin: the tile's centre on its surface."""
        self.tile_difficulty = np.zeros(cfg.num_rows)
        """Difficulty of each row."""
        self.boxes: list[tuple[np.ndarray, np.ndarray]] = []
        """``(centre [3], half_size [3])`` of every box, world frame."""
        for row in range(cfg.num_rows):
            difficulty = lerp(cfg.difficulty_range, row / max(cfg.num_rows - 1, 1))
            self.tile_difficulty[row] = difficulty
            for col in range(cfg.num_cols):
                tile = make_tile(cfg.sub_terrains[self.tile_types[col]], difficulty, rng, cfg.size, hs)
                self._place(row, col, tile)

    def _column_types(self) -> list[str]:
        names = list(self.cfg.sub_terrains)
        share = np.array([self.cfg.sub_terrains[n].proportion for n in names], dtype=float)
        if share.sum() <= 0:
            raise ValueError("terrains: the sub_terrains' proportions sum to 0")
        edges = np.cumsum(share / share.sum())
        cols = self.cfg.num_cols
        return [names[min(int(np.searchsorted(edges, (c + 0.5) / cols)), len(names) - 1)] for c in range(cols)]

    def tile_center(self, row: int, col: int) -> np.ndarray:
        sx, sy = self.cfg.size
        return np.array([(row + 0.5) * sx - self.cfg.num_rows * sx / 2, (col + 0.5) * sy - self.cfg.num_cols * sy / 2])

    def _place(self, row: int, col: int, tile: Tile) -> None:
        nx, ny = self.tile_samples
        a, b = self.border_samples + row * nx, self.border_samples + col * ny
        self.heights[a : a + nx, b : b + ny] = tile.heights
        centre = self.tile_center(row, col)
        self.tile_origins[row, col] = (*centre, tile.origin_z)
        for pos, half in tile.boxes:
            self.boxes.append((pos + np.array([*centre, 0.0]), half))

    def add_to_spec(self, spec: mujoco.MjSpec, rgba=(0.35, 0.4, 0.45, 1.0)) -> None:
        """The height field (asset and geom ``terrain``) and the boxes (geoms ``terrain_box<k>``) in ``spec``'s world."""
        hs = self.cfg.horizontal_scale
        NX, NY = self.heights.shape
        low, high = float(self.heights.min()), float(self.heights.max())
        elevation = max(high - low, 1e-3)  # MuJoCo wants a positive elevation, even for flat ground
        spec.add_hfield(
            name=HFIELD_NAME,
            size=[(NX - 1) * hs / 2, (NY - 1) * hs / 2, elevation, 1.0],
            nrow=NY,
            ncol=NX,
            userdata=((self.heights.T - low) / elevation).ravel().tolist(),  # MuJoCo: row r is y, column c is x
        )
        world = spec.worldbody
        world.add_geom(
            name=HFIELD_NAME,
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname=HFIELD_NAME,
            pos=(self.x_min + (NX - 1) * hs / 2, self.y_min + (NY - 1) * hs / 2, low),
            friction=self.cfg.friction,
            rgba=rgba,
        )
        for k, (pos, half) in enumerate(self.boxes):
            world.add_geom(
                name=f"{BOX_PREFIX}{k}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=half,
                friction=self.cfg.friction, rgba=rgba,
            )

    def height_at(self, x: float, y: float) -> float:
        """The height-field sample nearest ``(x, y)`` (world frame; boxes not included)."""
        hs = self.cfg.horizontal_scale
        a = int(round((x - self.x_min) / hs))
        b = int(round((y - self.y_min) / hs))
        return float(self.heights[a, b])
