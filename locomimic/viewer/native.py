"""MuJoCo's own viewer on one world of a batched env (``locomimic-play viewer=native``).

``mujoco.viewer.launch_passive`` opens a window on a display; each frame copies the world's ``qpos`` into a
CPU ``MjData`` of the render model (the scene with a checker floor and a sky, :func:`render_model`) and
syncs the window. A tracking task's play variant has the reference in its scene (the ghost entity), so
it is drawn too. Keys, as in MuJoCo's own simulate: space pauses and resumes, the right arrow steps once
while paused, backspace resets every world.
"""

from __future__ import annotations

import os
import sys

import mujoco

from locomimic.viewer.loop import PlayControls

KEY_SPACE, KEY_BACKSPACE, KEY_RIGHT = 32, 259, 262
"""GLFW key codes of the pause, reset and single-step keys."""


def display_problem() -> str | None:
    """Why no window can open here (None: a display exists)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    if os.environ.get("MUJOCO_GL", "glfw").lower() != "glfw":
        return f"MUJOCO_GL={os.environ['MUJOCO_GL']} renders offscreen only (the viewer needs glfw)"
    return None


class NativeViewer:
    """A passive MuJoCo viewer window on world ``world`` of ``env``."""

    def __init__(self, env, world: int = 0):
        import mujoco.viewer

        from locomimic.envs.render import render_model

        self.env, self.world = env, world
        self.controls = PlayControls()
        self.model = render_model(env.scene.spec)
        self.data = mujoco.MjData(self.model)
        self.handle = mujoco.viewer.launch_passive(self.model, self.data, key_callback=self._key)
        robot = next(iter(env.scene.entities.values()))
        with self.handle.lock():
            self.handle.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            self.handle.cam.trackbodyid = robot.root_body_id
            self.handle.cam.distance, self.handle.cam.elevation = 3.0, -15.0

    def _key(self, key: int) -> None:
        if key == KEY_SPACE:
            self.controls.paused = not self.controls.paused
        elif key == KEY_RIGHT:
            self.controls.paused = True
            self.controls.pending_steps += 1
        elif key == KEY_BACKSPACE:
            self.controls.reset = True

    def show(self, sim_time: float) -> None:
        qpos = self.env.sim.data.qpos[self.world].cpu().numpy()  # one copy of one world's state
        with self.handle.lock():
            self.data.qpos[:] = qpos
            self.data.time = sim_time
            mujoco.mj_kinematics(self.model, self.data)
        self.handle.sync()

    def is_open(self) -> bool:
        return self.handle.is_running()

    def close(self) -> None:
        self.handle.close()
