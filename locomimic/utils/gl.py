"""The OpenGL backend for offscreen MuJoCo rendering on headless machines.

MuJoCo picks its OpenGL backend when it is first imported, from ``MUJOCO_GL``: setting the variable
later changes nothing. When it is unset (the usual case on a headless machine, where the default
GLFW needs a display), :func:`gl_backend` probes EGL, then OSMesa, each in a short-lived
subprocess, and switches this process's rendering to the first that makes a context.

Headless machines usually render in software (Mesa's llvmpipe behind EGL), where MuJoCo's default
4x multisampling and 4096² shadow map per light are most of a frame's cost (100 to 300 ms a frame
at 640 x 480, against 10 to 30 ms without: docs/performance.md, "Rendering").
:func:`offscreen_renderer` turns both off for every video locomimic renders.
"""

from __future__ import annotations

import functools
import importlib
import os
import subprocess
import sys

HEADLESS_BACKENDS = ("egl", "osmesa")
GHOST_RGBA = (0.35, 0.65, 1.0, 0.35)
"""The colour of a reference drawn beside the robot (a translucent blue copy): play, sim2sim, motion videos."""
MULTISAMPLES = 0
"""MSAA samples of the offscreen buffer (MuJoCo's default 4 triples the cost of a frame in software)."""
SHADOWS = False
"""Shadow maps (5x the cost of a frame in software); a checker floor shows the ground instead."""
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


def offscreen_renderer(model, width: int, height: int):
    """A ``mujoco.Renderer`` of ``model`` on :func:`gl_backend`'s backend, ``width`` x ``height``, without
    multisampling and without shadows (the offscreen buffer's size and samples are set on ``model``)."""
    import mujoco

    gl_backend()
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    model.vis.quality.offsamples = MULTISAMPLES
    renderer = mujoco.Renderer(model, height=height, width=width)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = SHADOWS
    return renderer
