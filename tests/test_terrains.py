"""The terrain generator: deterministic for a seed, each tile's heights as its config says, and in the MjSpec."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from locomimic.terrains import (
    BoxesTerrainCfg,
    FlatTerrainCfg,
    PyramidSlopeTerrainCfg,
    PyramidStairsTerrainCfg,
    RandomUniformTerrainCfg,
    TerrainGeneratorCfg,
)
from locomimic.terrains.generator import TerrainGenerator
from locomimic.terrains.sub_terrains import stairs_layout

SUB = {
    "flat": FlatTerrainCfg(),
    "rough": RandomUniformTerrainCfg(amplitude_range=(0.02, 0.1), noise_step=0.01),
    "slope": PyramidSlopeTerrainCfg(slope_range=(0.1, 0.4), platform_width=2.0),
    "slope_down": PyramidSlopeTerrainCfg(slope_range=(0.1, 0.4), platform_width=2.0, inverted=True),
    "stairs": PyramidStairsTerrainCfg(step_height_range=(0.05, 0.2), step_width=0.5, platform_width=2.0),
    "stairs_down": PyramidStairsTerrainCfg(step_height_range=(0.05, 0.2), step_width=0.5, platform_width=2.0, inverted=True),
    "boxes": BoxesTerrainCfg(num_boxes=4),
}


def _cfg(seed=0, **kw) -> TerrainGeneratorCfg:
    return TerrainGeneratorCfg(seed=seed, size=(4.0, 4.0), border_width=1.0, num_rows=3, num_cols=7, sub_terrains=SUB, **kw)


def _surface(m, d, x, y) -> float:
    geomid = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, y, 10.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert dist >= 0, f"no terrain under ({x}, {y})"
    return 10.0 - dist


@pytest.fixture(scope="module")
def terrain():
    g = TerrainGenerator(_cfg())
    spec = mujoco.MjSpec()
    g.add_to_spec(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return g, m, d


def test_same_seed_same_terrain_other_seed_other_roughness():
    a, b, c = TerrainGenerator(_cfg(0)), TerrainGenerator(_cfg(0)), TerrainGenerator(_cfg(1))
    np.testing.assert_array_equal(a.heights, b.heights)
    assert [(p.tolist(), h.tolist()) for p, h in a.boxes] == [(p.tolist(), h.tolist()) for p, h in b.boxes]
    assert not np.array_equal(a.heights, c.heights)


def test_columns_follow_the_types_and_rows_the_difficulty(terrain):
    g, _, _ = terrain
    assert g.tile_types == list(SUB)
    np.testing.assert_allclose(g.tile_difficulty, [0.0, 0.5, 1.0])


def test_tiles_heights_match_their_config(terrain):
    g, m, d = terrain
    types = {name: col for col, name in enumerate(g.tile_types)}
    nx, ny = g.tile_samples
    for row, difficulty in enumerate(g.tile_difficulty):
        def tile(name):
            a, b = g.border_samples + row * nx, g.border_samples + types[name] * ny
            return g.heights[a : a + nx, b : b + ny]

        assert np.all(tile("flat") == 0.0)
        rough = tile("rough")
        amplitude = 0.02 + difficulty * 0.08
        assert rough.min() >= 0.0 and rough.max() <= amplitude + 1e-9 and rough.std() > 0
        np.testing.assert_allclose(np.round(rough / 0.01), rough / 0.01, atol=1e-9)  # in noise steps
        slope = 0.1 + difficulty * 0.3
        top = slope * (2.0 - 1.0)  # edge to platform: 2 m half tile minus 1 m platform half-width
        for name, sign in (("slope", 1.0), ("slope_down", -1.0)):
            h = tile(name)
            assert h[0, 0] == 0.0 and h[nx // 2, ny // 2] == pytest.approx(sign * top)
            assert g.tile_origins[row, types[name], 2] == pytest.approx(sign * top)
            assert h[5, ny // 2] == pytest.approx(sign * slope * 0.5)  # 0.5 m in from the edge
        rings, step, _ = stairs_layout(SUB["stairs"], difficulty, (4.0, 4.0))
        assert rings == 2 and step == pytest.approx(0.05 + difficulty * 0.15)
        for name, sign in (("stairs", 1.0), ("stairs_down", -1.0)):
            ox, oy, oz = g.tile_origins[row, types[name]]
            assert oz == pytest.approx(sign * 3 * step)
            # the surface (height field or box top) on each ring and on the platform
            for k, inset in enumerate((0.25, 0.75)):
                assert _surface(m, d, ox - 2.0 + inset, oy + 0.1) == pytest.approx(sign * (k + 1) * step, abs=1e-5)
            assert _surface(m, d, ox + 0.3, oy - 0.2) == pytest.approx(oz, abs=1e-5)
        ox, oy, oz = g.tile_origins[row, types["boxes"]]
        assert oz == 0.0 and _surface(m, d, ox + 0.2, oy + 0.3) == pytest.approx(0.0, abs=1e-5)  # platform kept free


def test_spec_surface_equals_the_height_field(terrain):
    g, m, d = terrain
    rng = np.random.default_rng(0)
    types = {name: col for col, name in enumerate(g.tile_types)}
    for name in ("flat", "rough", "slope", "slope_down"):
        for row in range(3):
            ox, oy, _ = g.tile_origins[row, types[name]]
            for _ in range(5):
                # on a sample: the height field interpolates between samples
                x = ox + 0.1 * int(rng.integers(-15, 15))
                y = oy + 0.1 * int(rng.integers(-15, 15))
                assert _surface(m, d, x, y) == pytest.approx(g.height_at(x, y), abs=1e-4)


def test_border_is_flat_and_grid_centred(terrain):
    g, m, d = terrain
    assert _surface(m, d, g.x_min + 0.3, g.y_min + 0.3) == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(g.tile_origins[..., :2].mean(axis=(0, 1)), [0.0, 0.0], atol=1e-9)


def test_empty_or_zero_proportion_types_fail():
    with pytest.raises(ValueError, match="sub_terrains"):
        TerrainGenerator(TerrainGeneratorCfg(sub_terrains={}))
    with pytest.raises(ValueError, match="proportions"):
        TerrainGenerator(TerrainGeneratorCfg(sub_terrains={"flat": FlatTerrainCfg(proportion=0.0)}))
