"""The picture of docs/velocity.md: the rough velocity task's generated grid, rendered offscreen.

    python benchmarks/terrain_picture.py docs/img/terrain_rough.png

Rows (x) are the difficulty levels, easiest in front; columns (y) the tile types, one colour per type.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco
from PIL import Image

from locomimic.envs.render import render_model
from locomimic.tasks.velocity.velocity_env_cfg import rough_terrain_cfg
from locomimic.terrains.generator import TerrainGenerator
from locomimic.utils.gl import offscreen_renderer

TYPE_RGBA = {  # one colour per tile type, so the columns read apart
    "stairs": (0.55, 0.45, 0.35, 1), "stairs_down": (0.45, 0.40, 0.50, 1), "boxes": (0.40, 0.50, 0.40, 1),
    "rough": (0.50, 0.50, 0.55, 1), "slope": (0.55, 0.50, 0.35, 1), "slope_down": (0.35, 0.45, 0.55, 1),
}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--size", type=int, nargs=2, default=(1200, 640), metavar=("W", "H"))
    args = parser.parse_args()
    generator = TerrainGenerator(rough_terrain_cfg())
    spec = mujoco.MjSpec()
    spec.worldbody.add_light(pos=(0, 0, 60), dir=(0.3, 0.2, -1), type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             diffuse=(0.8, 0.8, 0.8))
    generator.add_to_spec(spec)
    model = render_model(spec)
    for k in range(model.ngeom):  # the boxes take their column's colour (the height field keeps its own)
        if model.geom(k).name.startswith("terrain_box"):
            cols, width = generator.cfg.num_cols, generator.cfg.size[1]
            col = min(max(int((model.geom_pos[k, 1] + cols * width / 2) // width), 0), cols - 1)
            model.geom_rgba[k] = TYPE_RGBA.get(generator.tile_types[col], model.geom_rgba[k])
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (0.0, 0.0, 0.0)
    camera.distance, camera.azimuth, camera.elevation = 120.0, 180.0, -42.0
    width, height = args.size
    with offscreen_renderer(model, width, height) as renderer:
        renderer.update_scene(data, camera)
        image = renderer.render()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(args.out, optimize=True)
    print(f"wrote {args.out}: {generator.cfg.num_rows} levels x {generator.cfg.num_cols} columns "
          f"({', '.join(dict.fromkeys(generator.tile_types))})")


if __name__ == "__main__":
    main()
