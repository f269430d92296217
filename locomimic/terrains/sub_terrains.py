"""Sub-terrain tiles: each type is a function of (cfg, difficulty, rng, size, horizontal_scale) -> :class:`Tile`.

Tile frame: centred on the tile, x and y in [-size/2, size/2). The height samples lie at
``-size/2 + k * horizontal_scale`` (k = 0 .. n-1); the next sample belongs to the neighbouring tile.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from locomimic.terrains.terrain_cfg import (
    BoxesTerrainCfg,
    FlatTerrainCfg,
    PyramidSlopeTerrainCfg,
    PyramidStairsTerrainCfg,
    RandomUniformTerrainCfg,
    SubTerrainCfg,
)

BOX_DEPTH = 0.1
"""How far [m] a box reaches below the surface it stands on (no gap where a height-field cell slopes)."""


@dataclass
class Tile:
    heights: np.ndarray
    """Height-field samples [m], ``[nx, ny]`` (x index first)."""
    boxes: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    """``(centre [3], half_size [3])`` of each box, tile frame."""
    origin_z: float = 0.0
    """Height [m] of the surface at the tile's centre: where a world standing on the tile has its origin."""


def lerp(pair: tuple[float, float], difficulty: float) -> float:
    return pair[0] + difficulty * (pair[1] - pair[0])


def _grid(size: tuple[float, float], hs: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample coordinates ``[nx, 1]`` and ``[1, ny]``, tile frame."""
    nx, ny = (int(round(s / hs)) for s in size)
    return (-size[0] / 2 + hs * np.arange(nx))[:, None], (-size[1] / 2 + hs * np.arange(ny))[None, :]


def flat(cfg: FlatTerrainCfg, difficulty, rng, size, hs) -> Tile:
    x, y = _grid(size, hs)
    return Tile(np.zeros((x.shape[0], y.shape[1])))


def random_uniform(cfg: RandomUniformTerrainCfg, difficulty, rng, size, hs) -> Tile:
    x, y = _grid(size, hs)
    amplitude = lerp(cfg.amplitude_range, difficulty)
    levels = int(np.floor(amplitude / cfg.noise_step + 1e-9))
    heights = rng.integers(0, levels + 1, size=(x.shape[0], y.shape[1])) * cfg.noise_step
    return Tile(heights, origin_z=float(heights[x.shape[0] // 2, y.shape[1] // 2]))


def pyramid_slope(cfg: PyramidSlopeTerrainCfg, difficulty, rng, size, hs) -> Tile:
    x, y = _grid(size, hs)
    slope = lerp(cfg.slope_range, difficulty)
    # distance from the tile's edge along the nearer axis, capped at the platform
    to_edge = np.minimum(size[0] / 2 - np.abs(x), size[1] / 2 - np.abs(y))
    top = min(size) / 2 - cfg.platform_width / 2
    heights = slope * np.clip(to_edge, 0.0, max(top, 0.0))
    sign = -1.0 if cfg.inverted else 1.0
    return Tile(sign * heights, origin_z=sign * slope * max(top, 0.0))


def stairs_layout(cfg: PyramidStairsTerrainCfg, difficulty, size) -> tuple[int, float, float]:
    """``(number of rings, step height, platform half-width)`` of a stairs tile."""
    half = min(size) / 2
    rings = max(int(np.floor((half - cfg.platform_width / 2) / cfg.step_width)), 0)
    return rings, lerp(cfg.step_height_range, difficulty), half - rings * cfg.step_width


def pyramid_stairs(cfg: PyramidStairsTerrainCfg, difficulty, rng, size, hs) -> Tile:
    """Ring ``k`` (0: outermost) has its top at ``sign * (k + 1) * h``, the platform at ``sign * (rings + 1) * h``.

    Up: the height field is 0 and each level is one square box standing on it, every square inside (and taller
    than) the one before, so a tile takes ``rings + 1`` boxes. Down: the height field under the tile is the
    platform's level (its first row and column stay 0, so the neighbour's cell next to this tile does not slope
    into the pit; the outer ring covers them) and each ring is four boxes standing on it. Fewer geoms matter:
    every static geom is a broadphase candidate of every robot geom."""
    x, y = _grid(size, hs)
    rings, h, platform_half = stairs_layout(cfg, difficulty, size)
    sign = -1.0 if cfg.inverted else 1.0
    floor = -(rings + 1) * h if cfg.inverted else 0.0
    heights = np.full((x.shape[0], y.shape[1]), floor)
    heights[0, :] = 0.0
    heights[:, 0] = 0.0
    boxes = []
    half_x, half_y = size[0] / 2, size[1] / 2
    for k in range(rings + 1):
        outer_x, outer_y = half_x - k * cfg.step_width, half_y - k * cfg.step_width
        top = sign * (k + 1) * h
        if not cfg.inverted:
            boxes.append((np.array([0.0, 0.0, (top - BOX_DEPTH) / 2]), np.array([outer_x, outer_y, (top + BOX_DEPTH) / 2])))
        elif k < rings:  # the pit's platform is the height field itself
            boxes += _ring(outer_x, outer_y, cfg.step_width, floor - BOX_DEPTH, top)
    return Tile(heights, boxes, origin_z=sign * (rings + 1) * h)


def _ring(outer_x: float, outer_y: float, width: float, bottom: float, top: float) -> list:
    """Four boxes of a square ring between half-widths ``outer - width`` and ``outer``, from ``bottom`` to ``top``."""
    zc, zh = (top + bottom) / 2, (top - bottom) / 2
    inner_y = outer_y - width
    return [
        (np.array([0.0, s * (outer_y - width / 2), zc]), np.array([outer_x, width / 2, zh])) for s in (-1, 1)
    ] + [
        (np.array([s * (outer_x - width / 2), 0.0, zc]), np.array([width / 2, inner_y, zh])) for s in (-1, 1)
    ]


def boxes(cfg: BoxesTerrainCfg, difficulty, rng, size, hs) -> Tile:
    x, y = _grid(size, hs)
    tallest = lerp(cfg.box_height_range, difficulty)
    out = []
    while len(out) < cfg.num_boxes:
        side = rng.uniform(*cfg.box_size_range, size=2)
        centre = rng.uniform(-0.5, 0.5, size=2) * (np.asarray(size) - side)
        # keep the centre platform free: the box's square must miss the platform's square
        if np.all(np.abs(centre) < (side + cfg.platform_width) / 2):
            continue
        height = rng.uniform(0.2, 1.0) * tallest
        out.append((np.array([*centre, (height - BOX_DEPTH) / 2]), np.array([*(side / 2), (height + BOX_DEPTH) / 2])))
    return Tile(np.zeros((x.shape[0], y.shape[1])), out)


_TILE_FUNCTIONS = {
    FlatTerrainCfg: flat,
    RandomUniformTerrainCfg: random_uniform,
    PyramidSlopeTerrainCfg: pyramid_slope,
    PyramidStairsTerrainCfg: pyramid_stairs,
    BoxesTerrainCfg: boxes,
}


def make_tile(cfg: SubTerrainCfg, difficulty: float, rng: np.random.Generator, size, hs) -> Tile:
    for cls in type(cfg).__mro__:
        if cls in _TILE_FUNCTIONS:
            return _TILE_FUNCTIONS[cls](cfg, difficulty, rng, size, hs)
    raise TypeError(f"terrains: no tile function for {type(cfg).__name__} (known: {[c.__name__ for c in _TILE_FUNCTIONS]})")
