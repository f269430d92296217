"""Configs of the terrain generator and its sub-terrain types (no simulator imported).

A sub-terrain's parameters that grow with difficulty are ``(easy, hard)`` pairs: a tile of difficulty
``d`` in [0, 1] takes ``easy + d * (hard - easy)``. The sizes follow Isaac Lab's ``ROUGH_TERRAINS_CFG``: 8 m
tiles, 20 m border, 10 levels x 20 columns, 0.1 m grid, stairs 0.05-0.23 m high and 0.3 m deep around a 3 m
platform, slopes up to 0.4 around a 2 m platform, roughness 0.02-0.10 m. Unlike Isaac Lab, the roughness grows
with difficulty, and the boxes are scattered rather than a grid (fewer geoms).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from locomimic.utils.validation import at_least, count, non_negative, ordered_pair, positive


@dataclass(kw_only=True)
class SubTerrainCfg:
    """One tile type; :func:`locomimic.terrains.sub_terrains.make_tile` dispatches on the class."""

    proportion: float = field(default=1.0, metadata=non_negative())
    """Share of the columns given to this type (normalised over the generator's types)."""


@dataclass(kw_only=True)
class FlatTerrainCfg(SubTerrainCfg):
    """Flat ground at z = 0."""


@dataclass(kw_only=True)
class RandomUniformTerrainCfg(SubTerrainCfg):
    """Height field noise: every grid sample uniform in [0, amplitude], in steps of ``noise_step``."""

    amplitude_range: tuple[float, float] = field(default=(0.02, 0.10), metadata=ordered_pair(0.0))
    """Largest bump [m] at difficulty 0 and at difficulty 1."""
    noise_step: float = field(default=0.005, metadata=positive("m"))
    """Height quantum [m] of the noise."""


@dataclass(kw_only=True)
class PyramidSlopeTerrainCfg(SubTerrainCfg):
    """A square pyramid rising (``inverted``: falling) from the tile's edge at z = 0 to a flat platform."""

    slope_range: tuple[float, float] = field(default=(0.0, 0.4), metadata=ordered_pair(0.0))
    """Slope (rise over run) at difficulty 0 and at difficulty 1."""
    platform_width: float = field(default=2.0, metadata=positive("m"))
    """Side [m] of the flat square at the tile's centre (where the world's origin is)."""
    inverted: bool = False
    """A pit: the platform lies below the edge (walking out of it is walking up)."""


@dataclass(kw_only=True)
class PyramidStairsTerrainCfg(SubTerrainCfg):
    """Square rings of box steps from the edge to a centre platform, each ``step_height`` above (``inverted``:
    below) the ring outside it; the first ring is one step above (below) the ground at the tile's edge."""

    step_height_range: tuple[float, float] = field(default=(0.05, 0.23), metadata=ordered_pair(0.0))
    """Step height [m] at difficulty 0 and at difficulty 1."""
    step_width: float = field(default=0.3, metadata=positive("m"))
    """Tread depth [m] of one ring."""
    platform_width: float = field(default=3.0, metadata=positive("m"))
    """Smallest side [m] of the centre platform (it takes what the whole steps leave, at least this)."""
    inverted: bool = False
    """Stairs down into a pit (the platform is the lowest level)."""


@dataclass(kw_only=True)
class BoxesTerrainCfg(SubTerrainCfg):
    """Boxes of random height scattered on flat ground, away from the centre platform."""

    box_height_range: tuple[float, float] = field(default=(0.02, 0.15), metadata=ordered_pair(0.0))
    """Largest box height [m] at difficulty 0 and at difficulty 1 (each box uniform in [0.2, 1] of it)."""
    box_size_range: tuple[float, float] = field(default=(0.4, 1.0), metadata=ordered_pair(0.0))
    """Side [m] of a box, uniform in this range."""
    num_boxes: int = field(default=12, metadata=count(0))
    """Boxes per tile."""
    platform_width: float = field(default=2.0, metadata=positive("m"))
    """Side [m] of the box-free square at the tile's centre."""


@dataclass(kw_only=True)
class TerrainGeneratorCfg:
    """A ``num_rows`` x ``num_cols`` grid of tiles: row ``i`` has difficulty ``i / (num_rows - 1)`` scaled into
    ``difficulty_range``, the columns are shared among ``sub_terrains`` by their proportions."""

    seed: int = 0
    """Seed of the generator's numpy RNG: the same seed gives the same terrain."""
    size: tuple[float, float] = field(default=(8.0, 8.0), metadata=positive("m"))
    """Tile size [m] along x and y."""
    border_width: float = field(default=20.0, metadata=non_negative())
    """Flat ground [m] around the grid."""
    num_rows: int = field(default=10, metadata=count(1))
    """Difficulty levels (rows, along x)."""
    num_cols: int = field(default=20, metadata=count(1))
    """Tiles per level (columns, along y)."""
    horizontal_scale: float = field(default=0.1, metadata=positive("m"))
    """Height-field grid spacing [m]."""
    difficulty_range: tuple[float, float] = field(default=(0.0, 1.0), metadata=ordered_pair(0.0))
    """Difficulty of the first and of the last row."""
    friction: tuple[float, float, float] = field(default=(1.0, 0.005, 0.0001), metadata=non_negative())
    """Sliding, torsional and rolling friction of the height field and the boxes."""
    sub_terrains: dict[str, SubTerrainCfg] = field(default_factory=lambda: {"flat": FlatTerrainCfg()})
    """Tile types by name."""
    max_init_level: int = field(default=0, metadata=at_least(0))
    """Worlds start on a level uniform in [0, max_init_level] (clipped to the rows)."""
