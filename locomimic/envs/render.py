"""Offscreen rendering of one world of a batched env (for play videos and debugging).

MuJoCo picks its OpenGL backend when it is first imported, from ``MUJOCO_GL``: setting the variable
later changes nothing. When it is unset (the usual case on a headless machine, where the default
GLFW needs a display), :func:`gl_backend` probes EGL, then OSMesa, each in a short-lived
subprocess, and switches this process's rendering to the first that makes a context.
"""

from __future__ import annotations

import functools
import importlib
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

HEADLESS_BACKENDS = ("egl", "osmesa")
_PROBE = (
    "import mujoco; r = mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 8, 8); "
    "r.render(); r.close()"
)


def _probe(backend: str) -> str | None:
    """None when a fresh process renders with ``backend``, else the last line of its error."""
    probe = subprocess.run(
        [sys.executable, "-c", _PROBE], env={**os.environ, "MUJOCO_GL": backend},
        capture_output=True, text=True, timeout=120,
    )
    return None if probe.returncode == 0 else (probe.stderr.strip().splitlines() or ["no output"])[-1]


@functools.cache
def gl_backend() -> str:
    """The OpenGL backend for offscreen rendering: ``MUJOCO_GL`` if set, else the first of egl, osmesa that works.

    Raises ``RuntimeError`` naming what was tried when none works (on Debian, ``libegl1`` provides EGL).
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if requested:  # MuJoCo already chose it at import; only check that it works
        error = _probe(requested)
        if error is not None:
            raise RuntimeError(f"offscreen rendering with MUJOCO_GL={requested} fails: {error}")
        return requested
    failures = []
    for name in HEADLESS_BACKENDS:
        error = _probe(name)
        if error is None:
            gl_context = importlib.import_module("mujoco.rendering.classic.gl_context")
            gl_context.GLContext = importlib.import_module(f"mujoco.{name}").GLContext
            os.environ["MUJOCO_GL"] = name  # child processes start on the same backend
            return name
        failures.append(f"{name}: {error}")
    raise RuntimeError("no offscreen OpenGL backend works (MUJOCO_GL unset): " + "; ".join(failures))


class EnvRenderer:
    def __init__(self, env, width: int = 640, height: int = 480, track_body: str | None = None):
        gl_backend()
        self.env = env
        self.model = env.scene.mj_model
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height=height, width=width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        robot = next(iter(env.scene.entities.values()))
        self.camera.trackbodyid = robot.root_body_id if track_body is None else self.model.body(track_body).id
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 3.0, -15.0, 90.0

    def render(self, world: int = 0) -> np.ndarray:
        d = self.env.sim.data
        self.data.qpos[:] = d.qpos[world].detach().cpu().numpy()
        self.data.qvel[:] = d.qvel[world].detach().cpu().numpy()
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, self.camera)
        return self.renderer.render().copy()

    @staticmethod
    def write(frames: list[np.ndarray], path: str | Path, fps: int = 50) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        import imageio.v2 as imageio

        if path.suffix == ".mp4":
            imageio.mimwrite(path, frames, fps=fps, macro_block_size=1)
        else:
            path.mkdir(exist_ok=True)
            for i, frame in enumerate(frames):
                imageio.imwrite(path / f"frame_{i:05d}.png", frame)
        return path
