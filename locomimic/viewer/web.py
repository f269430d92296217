"""A live browser viewer of a batched env on viser (``locomimic-play viewer=web``).

The scene is built once from the model's visible geoms (:mod:`.geometry`): one batched viser mesh per
``(body, colour)``, instanced over the shown worlds, the terrain's static meshes, and a grid for each plane.
Each frame is read in one device-to-host copy (:mod:`.snapshot`) and sent by a thread of its own, one pose per
body and world (viser's Python cost, about 40 us a property, stays off the env's loop);
a tracking task's play variant has the reference as a ghost entity in its scene, drawn translucent from its
own geom colours (:data:`locomimic.utils.gl.GHOST_RGBA`).

The GUI sets :class:`PlayControls` (pause, single step, reset, playback speed) and the view: which world
the camera follows, how many worlds are shown side by side and how far apart. It shows the simulated time,
the followed world's weighted reward terms and episode time as live plots, and, for velocity tasks, the
commanded velocity of each shown world as an arrow.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
import warnings

import mujoco
import numpy as np

from locomimic.deploy.frames import quat_apply, yaw_quat
from locomimic.viewer.geometry import model_meshes
from locomimic.viewer.loop import PlayControls
from locomimic.viewer.snapshot import Frame, SnapshotReader

MAX_SHOWN = 64
"""At most this many worlds are drawn side by side."""
DEFAULT_SHOWN = 16
SPACING_M = 2.0
"""Default distance between worlds drawn side by side (worlds on a generated terrain: 0, each is on its tile)."""
PLOT_EVERY = 5
"""Frames between two updates of the plots (10 a second at the usual 0.02 s step)."""
PLOT_SECONDS = 5.0
"""Simulated seconds of history in the plots."""
ARROW_LIFT_M = 0.5
"""The velocity arrow starts this high above the robot's root."""
CAMERA_OFFSET = (2.5, -2.5, 1.2)
"""Where a new browser's camera sits relative to the followed robot's root."""
COMMAND_RGB = (230, 60, 40)
SERIES_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                  "#bcbd22", "#17becf")


def _rgb255(rgba) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in rgba[:3])


class WebViewer:
    """Serves ``env``'s worlds at ``http://host:port`` while :func:`locomimic.viewer.loop.watch` steps it."""

    def __init__(self, env, host: str, port: int):
        import viser
        from viser import uplot

        self.env = env
        self.controls = PlayControls()
        self._lock = threading.Lock()  # the GUI's callbacks run in viser's threads
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: the command prints the URL itself
            self.server = viser.ViserServer(host=host, port=port, label="locomimic", verbose=False)
        if self.server.get_port() != port:  # viser moves on to a free port; the command asked for this one
            self.server.stop()
            raise OSError(f"port {port} is in use")
        self.url = f"http://{host}:{port}"
        model = env.scene.mj_model
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        self.bodies, static, planes = model_meshes(model, data)
        self.root_body = next(iter(env.scene.entities.values())).root_body_id
        body_ids = sorted({m.body_id for m in self.bodies} | {self.root_body})
        self._column = {b: i for i, b in enumerate(body_ids)}
        self.reader = SnapshotReader(env, body_ids)
        terrain = env.cfg.scene.terrain
        on_tiles = terrain is not None and terrain.generator is not None

        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_light_hemisphere("/light/sky", sky_color=(230, 238, 255), ground_color=(90, 90, 100), intensity=0.6)
        scene.add_light_directional("/light/sun", wxyz=(0.88, 0.28, -0.36, 0.12), intensity=1.0)
        for k, plane in enumerate(planes):
            width, height = (2 * s if s > 0 else 200.0 for s in plane.half_size)
            scene.add_grid(f"/static/plane{k}", width=width, height=height, position=plane.pos, cell_size=0.5,
                           section_size=1.0, plane_color=_rgb255(plane.rgba), plane_opacity=1.0,
                           cell_color=(150, 155, 160), section_color=(110, 115, 120), fade_distance=60.0)
        for mesh in static:
            scene.add_mesh_simple(f"/static/{mesh.name}", mesh.vertices, mesh.faces, color=_rgb255(mesh.rgba),
                                  flat_shading=True)

        gui = self.server.gui
        with gui.add_folder("Play"):
            self.sim_time = gui.add_markdown("sim time 0.00 s")
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider("Speed", min=0.1, max=4.0, step=0.1, initial_value=1.0)
        with gui.add_folder("View"):
            self.follow = gui.add_number("Follow world", 0, min=0, max=env.num_envs - 1, step=1)
            self.shown = gui.add_slider("Worlds shown", min=1, max=min(env.num_envs, MAX_SHOWN), step=1,
                                        initial_value=min(env.num_envs, DEFAULT_SHOWN))
            self.spacing = gui.add_slider("Spacing (m)", min=0.0, max=10.0, step=0.25,
                                          initial_value=0.0 if on_tiles else SPACING_M)
            self.camera_follows = gui.add_checkbox("Camera follows", True)
        with gui.add_folder("Followed world"):
            self.episode = gui.add_markdown("")
            names = self.reader.reward_names
            self._history = max(2, round(PLOT_SECONDS / env.step_dt))
            self._plot_x: list[float] = []
            self._plot_terms: list[np.ndarray] = []
            self._plot_episode: list[float] = []
            empty = np.zeros(0)
            self.reward_plot = gui.add_uplot(
                (empty, *(empty for _ in names)),
                (uplot.Series(label="time (s)"),
                 *(uplot.Series(label=n, stroke=SERIES_COLOURS[i % len(SERIES_COLOURS)], width=1.5)
                   for i, n in enumerate(names))),
                title="reward terms (weighted, per s)", aspect=1.2, scales={"x": uplot.Scale(time=False)},
            )
            self.length_plot = gui.add_uplot(
                (empty, empty), (uplot.Series(label="time (s)"), uplot.Series(label="episode (s)", stroke="#444")),
                title="episode length (s)", aspect=2.0, scales={"x": uplot.Scale(time=False)},
            )

        self.pause.on_click(lambda _: self._toggle_pause())
        self.step.on_click(lambda _: self._step_once())
        self.reset.on_click(lambda _: setattr(self.controls, "reset", True))
        self.speed.on_update(lambda _: setattr(self.controls, "speed", float(self.speed.value)))
        self.shown.on_update(lambda _: self._clear_meshes())
        self.follow.on_update(lambda _: self._follow_changed())

        self._handles: list = []
        self._arrows = None
        self._target = np.zeros(3)  # the followed root, where the cameras look
        self.frames_sent = 0
        self.send_seconds = 0.0
        """Frames sent to viser and the time the sender spent on them (docs/viewer.md's measurement)."""
        self._last_time = 0.0
        self._closed = False
        self._pending: tuple | None = None  # the newest frame not yet sent
        self._sending = False
        self._mailbox = threading.Condition()
        self._sender = threading.Thread(target=self._send_frames, name="viewer-sender", daemon=True)
        self._sender.start()

    # ------------------------------------------------------------------ controls
    def _toggle_pause(self) -> None:
        self.controls.paused = not self.controls.paused
        self.pause.label = "Resume" if self.controls.paused else "Pause"
        self._show_time()

    def _step_once(self) -> None:
        if not self.controls.paused:
            self._toggle_pause()
        self.controls.pending_steps += 1

    def _follow_changed(self) -> None:
        with self._lock:
            self._plot_x.clear(), self._plot_terms.clear(), self._plot_episode.clear()
        self._clear_meshes()

    def _clear_meshes(self) -> None:
        """Drop the instanced meshes: the next frame adds them again for the worlds now shown."""
        with self._lock:
            for handle in self._handles:
                handle.remove()
            self._handles = []
            if self._arrows is not None:
                self._arrows.remove()
                self._arrows = None

    # ------------------------------------------------------------------ frames
    def shown_worlds(self) -> list[int]:
        """The followed world and the ones after it, as many as ``Worlds shown``."""
        n = self.env.num_envs
        first = int(np.clip(self.follow.value, 0, n - 1))
        return [(first + k) % n for k in range(min(int(self.shown.value), n))]

    def offsets(self, count: int) -> np.ndarray:
        """``[count, 3]`` display offsets of the shown worlds: a square grid ``Spacing`` apart, the followed at 0."""
        cols = math.ceil(math.sqrt(count))
        k = np.arange(count)
        grid = np.stack([-(k // cols), k % cols, np.zeros(count)], axis=-1)
        return grid * float(self.spacing.value)

    def show(self, sim_time: float) -> None:
        """Read the shown worlds (the frame's one device-to-host copy) and hand them to the sender thread; a frame
        the sender has not taken yet is replaced (the browser gets the newest, the env never waits on viser)."""
        worlds = self.shown_worlds()
        frame = self.reader.read(worlds, worlds[0])
        with self._mailbox:
            self._pending = (sim_time, worlds, frame)
            self._mailbox.notify()

    def flush(self) -> None:
        """Wait until the sender has sent the last frame handed to it."""
        with self._mailbox:
            self._mailbox.wait_for(lambda: self._pending is None and not self._sending or self._closed)

    def _send_frames(self) -> None:
        while True:
            with self._mailbox:
                self._sending = False
                self._mailbox.notify_all()
                self._mailbox.wait_for(lambda: self._pending is not None or self._closed)
                if self._closed:
                    return
                (sim_time, worlds, frame), self._pending, self._sending = self._pending, None, True
            start = time.perf_counter()
            self._send(sim_time, worlds, frame)
            self.send_seconds += time.perf_counter() - start

    def _send(self, sim_time: float, worlds: list[int], frame: Frame) -> None:
        self._last_time = sim_time
        with self._lock, self.server.atomic():
            self._pose(frame, self.offsets(len(worlds)))
            self._point_cameras(frame.body_pos[0, self._column[self.root_body]])
            self._show_time()
            self._record(sim_time, worlds[0], frame)
        self.frames_sent += 1

    def _pose(self, frame: Frame, offsets: np.ndarray) -> None:
        scene = self.server.scene
        if not self._handles:
            for k, mesh in enumerate(self.bodies):
                col = self._column[mesh.body_id]
                self._handles.append(scene.add_batched_meshes_simple(
                    f"/worlds/mesh{k}", mesh.vertices, mesh.faces,
                    batched_wxyzs=frame.body_quat[:, col], batched_positions=frame.body_pos[:, col] + offsets,
                    batched_colors=_rgb255(mesh.rgba), opacity=mesh.rgba[3] if mesh.rgba[3] < 1.0 else None,
                    lod="off", cast_shadow=False, receive_shadow=False,
                ))
        else:
            for handle, mesh in zip(self._handles, self.bodies):
                col = self._column[mesh.body_id]
                handle.batched_positions = frame.body_pos[:, col] + offsets
                handle.batched_wxyzs = frame.body_quat[:, col]
        if frame.velocity_command is not None:
            root = self._column[self.root_body]
            start = frame.body_pos[:, root] + offsets + np.array([0.0, 0.0, ARROW_LIFT_M])
            planar = np.concatenate([frame.velocity_command[:, :2], np.zeros_like(frame.velocity_command[:, :1])], -1)
            step = quat_apply(yaw_quat(frame.body_quat[:, root]), planar)  # the command is in the yaw frame
            points = np.stack([start, start + step], axis=1)  # [W, 2, 3]
            if self._arrows is None:
                self._arrows = scene.add_arrows("/worlds/command", points, COMMAND_RGB, shaft_radius=0.015,
                                                head_radius=0.04, head_length=0.08)
            else:
                self._arrows.points = points

    def _point_cameras(self, target: np.ndarray) -> None:
        """Aim every camera at the followed root, keeping its orbit around it (the user's); a new browser and
        Reset View start beside it."""
        moved = not np.allclose(target, self._target, atol=1e-4)
        self._target = np.array(target, dtype=np.float64)
        if self.camera_follows.value and moved:
            with warnings.catch_warnings():  # a browser that just closed: its camera no longer matters
                warnings.simplefilter("ignore")
                for client in self.server.get_clients().values():
                    camera = client.camera
                    if camera.update_timestamp == 0:  # the browser has not said where its camera is yet
                        continue
                    orbit = camera.position - camera.look_at
                    camera.position = self._target + orbit  # moves look_at along ...
                    camera.look_at = self._target  # ... which then points at the robot exactly
        if self.frames_sent % PLOT_EVERY == 0:
            self.server.initial_camera.position = self._target + np.asarray(CAMERA_OFFSET)
            self.server.initial_camera.look_at = self._target

    def _show_time(self) -> None:
        state = "paused" if self.controls.paused else f"{self.controls.speed:g}x"
        self.sim_time.content = f"sim time {self._last_time:.2f} s ({state})"

    def _record(self, sim_time: float, world: int, frame: Frame) -> None:
        self._plot_x.append(sim_time)
        self._plot_terms.append(frame.reward_terms)
        self._plot_episode.append(frame.episode_time)
        del self._plot_x[:-self._history], self._plot_terms[:-self._history], self._plot_episode[:-self._history]
        if self.frames_sent % PLOT_EVERY:
            return
        x = np.asarray(self._plot_x)
        terms = np.stack(self._plot_terms, axis=1)  # [T, frames]
        self.reward_plot.data = (x, *terms)
        self.length_plot.data = (x, np.asarray(self._plot_episode))
        self.episode.content = (f"world {world}: {frame.episode_time:.2f} s into its episode, "
                                f"reward {float(frame.reward_terms.sum()) * self.env.step_dt:+.4f} this step")

    # ------------------------------------------------------------------ lifetime
    def is_open(self) -> bool:
        return not self._closed

    def close(self) -> None:
        if not self._closed:
            with self._mailbox:
                self._closed = True
                self._mailbox.notify_all()
            self._sender.join()
            with contextlib.redirect_stdout(io.StringIO()):  # viser's "server stopped"
                self.server.stop()
