"""Offscreen rendering of one world of a batched env (play videos, debugging), on the OpenGL backend
of :func:`locomimic.utils.gl.gl_backend`.

The renderer draws its own model, compiled from a copy of the scene's spec with visuals added: a
checker texture on every plane without a material (the scene's ``terrain``, so the motion over the
ground shows) and a sky. The simulated model is never touched: physics runs on the warp copy of
``env.scene.mj_model``, compiled before the renderer exists, and the render model only receives
``qpos`` / ``qvel`` to pose its bodies.

Frames are drawn without shadows and multisampling (:func:`locomimic.utils.gl.offscreen_renderer`:
in software, as on most headless machines, they are most of a frame's cost); the checker shows the
ground.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from locomimic.utils.gl import offscreen_renderer

CHECKER_RGB = ((0.52, 0.56, 0.60), (0.32, 0.36, 0.40))
"""The two tile colours of the floor; one tile is ``CHECKER_TILE_M`` wide."""
CHECKER_TILE_M = 0.5
SKY_RGB = ((0.62, 0.74, 0.86), (0.20, 0.24, 0.30))
"""Top and bottom of the sky's gradient (a scene without a skybox of its own)."""
VIDEO_FPS = 30
"""At most this many frames per second of simulated time: a video shows every k-th env step (25 fps at the
usual 0.02 s step), in real time, for half the rendering and encoding of one frame a step."""
RENDER_PREFIX = "render/"
"""Names of the textures and materials the renderer adds (they exist only in the render model)."""


def frame_stride(step_dt: float) -> int:
    """Env steps per video frame: the smallest whole number that keeps the video at or under ``VIDEO_FPS``."""
    return max(1, math.ceil(1.0 / (step_dt * VIDEO_FPS) - 1e-9))


def render_model(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """The model the renderer draws: a copy of ``spec`` (left as it is) with a checker on each
    plane that has no material and a gradient sky when there is none. Its ``qpos`` / ``qvel``
    layout is ``spec``'s."""
    spec = spec.copy()
    planes = [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE and not g.material]
    if planes:
        spec.add_texture(
            name=f"{RENDER_PREFIX}checker", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            width=256, height=256, rgb1=CHECKER_RGB[0], rgb2=CHECKER_RGB[1],
        )
        # a checker texture holds 2 x 2 tiles; texuniform repeats it per metre
        material = spec.add_material(name=f"{RENDER_PREFIX}floor", texrepeat=[0.5 / CHECKER_TILE_M] * 2, texuniform=True)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"{RENDER_PREFIX}checker"
        for geom in planes:
            geom.material = f"{RENDER_PREFIX}floor"
            geom.rgba = (1.0, 1.0, 1.0, 1.0)  # the material's colours as they are
    if not any(t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX for t in spec.textures):
        spec.add_texture(
            name=f"{RENDER_PREFIX}sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            width=64, height=64, rgb1=SKY_RGB[0], rgb2=SKY_RGB[1],
        )
    return spec.compile()


class EnvRenderer:
    """Renders world ``world`` of ``env`` from a camera that follows ``track_body`` (default: the first
    entity's root), with optional overlay text in the top-left corner."""

    def __init__(self, env, width: int = 640, height: int = 480, track_body: str | None = None):
        self.env = env
        self.model = render_model(env.scene.spec)
        self.data = mujoco.MjData(self.model)
        self.renderer = offscreen_renderer(self.model, width, height)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        robot = next(iter(env.scene.entities.values()))
        self.camera.trackbodyid = robot.root_body_id if track_body is None else self.model.body(track_body).id
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 3.0, -15.0, 90.0
        self._font = None

    def render(self, world: int = 0, overlay: Sequence[str] = ()) -> np.ndarray:
        """``[height, width, 3]`` uint8 image of ``world`` now, with the lines of ``overlay`` drawn on it."""
        d = self.env.sim.data
        self.data.qpos[:] = d.qpos[world].detach().cpu().numpy()
        self.data.qvel[:] = d.qvel[world].detach().cpu().numpy()
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, self.camera)
        frame = self.renderer.render()  # a new array each call
        if overlay:
            self._draw_text(frame, overlay)
        return frame

    def _draw_text(self, frame: np.ndarray, lines: Sequence[str]) -> None:
        """Write ``lines`` in white on a dark box in the top-left corner of ``frame``, in place."""
        from PIL import Image, ImageDraw, ImageFont

        if self._font is None:
            self._font = ImageFont.load_default(size=max(10, frame.shape[0] // 28))
        text = "\n".join(lines)
        probe = ImageDraw.Draw(Image.new("L", (1, 1)))
        left, top, right, bottom = probe.multiline_textbbox((0, 0), text, font=self._font)
        pad = max(3, frame.shape[0] // 100)
        h, w = min(frame.shape[0], bottom - top + 2 * pad), min(frame.shape[1], right - left + 2 * pad)
        corner = Image.fromarray(frame[:h, :w])  # only the corner goes through PIL: ~0.3 ms a frame
        draw = ImageDraw.Draw(corner)
        draw.rectangle((0, 0, w, h), fill=(20, 22, 26))
        draw.multiline_text((pad - left, pad - top), text, font=self._font, fill=(255, 255, 255))
        frame[:h, :w] = np.asarray(corner)
