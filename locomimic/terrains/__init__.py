"""Generated terrain: a grid of sub-terrain tiles (rows = difficulty levels, columns = types) laid into the
scene's MjSpec as one height field plus box primitives. The configs (:mod:`.terrain_cfg`) import numpy only."""

from locomimic.terrains.terrain_cfg import (
    BoxesTerrainCfg,
    FlatTerrainCfg,
    PyramidSlopeTerrainCfg,
    PyramidStairsTerrainCfg,
    RandomUniformTerrainCfg,
    SubTerrainCfg,
    TerrainGeneratorCfg,
)

__all__ = [
    "BoxesTerrainCfg",
    "FlatTerrainCfg",
    "PyramidSlopeTerrainCfg",
    "PyramidStairsTerrainCfg",
    "RandomUniformTerrainCfg",
    "SubTerrainCfg",
    "TerrainGeneratorCfg",
]
