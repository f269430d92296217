"""The live viewers of ``locomimic-play``: the model's geoms as meshes, the one-copy frame reader, the play loop's
controls, the refusals (one line each, before any env exists), the cost of a frame, and the web viewer in a
real headless Chromium."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time

import mujoco
import numpy as np
import pytest
import torch
from PIL import Image

from browser import Browser, find_chromium, free_port
from locomimic.viewer.geometry import model_meshes
from locomimic.viewer.launch import port_in_use
from locomimic.viewer.loop import PlayControls, watch

HAS_VISER = True
try:
    import viser  # noqa: F401
except ImportError:
    HAS_VISER = False
needs_viser = pytest.mark.skipif(not HAS_VISER, reason='needs the viewer extra: pip install -e ".[viewer]"')

SHAPES = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
    <hfield name="bumps" nrow="3" ncol="4" size="2 1 0.5 0.1" elevation="0 0 0 0  0 1 0.5 0  0 0 0 0"/>
    <material name="steel" rgba="0.1 0.2 0.3 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" rgba="0.5 0.5 0.5 1"/>
    <geom name="ground" type="hfield" hfield="bumps" pos="5 0 0"/>
    <body name="robot" pos="0 0 1">
      <freejoint/>
      <geom type="box" size="0.1 0.2 0.3" pos="0 0 0.5" rgba="1 0 0 1"/>
      <geom type="sphere" size="0.1" pos="0 0 -0.5" rgba="1 0 0 1"/>
      <geom type="capsule" size="0.05 0.2" material="steel"/>
      <geom type="mesh" mesh="tet" pos="1 0 0" material="steel"/>
      <geom type="box" size="1 1 1" group="3" rgba="0 1 0 1"/>
      <geom type="sphere" size="1" rgba="0 1 0 0"/>
      <body name="arm" pos="0 0 1">
        <joint type="hinge"/>
        <geom type="cylinder" size="0.05 0.3" rgba="0 0 1 0.4"/>
        <geom type="ellipsoid" size="0.1 0.2 0.3" rgba="0 0 1 0.4"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_model_meshes_merge_the_visible_geoms_per_body_and_colour():
    model = mujoco.MjModel.from_xml_string(SHAPES)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    bodies, static, planes = model_meshes(model, data)
    groups = {(model.body(m.body_id).name, m.rgba): m for m in bodies}
    # group 3 (collision) and the transparent sphere are left out; the material's colour wins over the geom's
    assert set(groups) == {("robot", (1.0, 0.0, 0.0, 1.0)), ("robot", (0.1, 0.2, 0.3, 1.0)),
                           ("arm", (0.0, 0.0, 1.0, 0.4))}
    red = groups["robot", (1.0, 0.0, 0.0, 1.0)]  # the box on top and the sphere below, in the body's frame
    np.testing.assert_allclose(red.vertices.min(0), [-0.1, -0.2, -0.6], atol=1e-3)
    np.testing.assert_allclose(red.vertices.max(0), [0.1, 0.2, 0.8], atol=1e-3)
    steel = groups["robot", (0.1, 0.2, 0.3, 1.0)]  # the capsule (z: +-0.25) and the tetrahedron mesh
    assert steel.vertices[:, 2].min() == pytest.approx(-0.25, abs=1e-3) and steel.vertices[:, 0].max() > 0.9
    arm = groups["arm", (0.0, 0.0, 1.0, 0.4)]
    np.testing.assert_allclose(arm.vertices.max(0), [0.1, 0.2, 0.3], atol=2e-3)  # the ellipsoid bounds both
    assert len(planes) == 1 and planes[0].half_size == (0.0, 0.0)
    (ground,) = static  # the height field, posed in the world: x in 5 +- 2, heights data * 0.5
    np.testing.assert_allclose(ground.vertices.min(0), [3.0, -1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(ground.vertices.max(0), [7.0, 1.0, 0.5], atol=1e-5)
    assert len(ground.faces) == 2 * (3 - 1) * (4 - 1)


@pytest.fixture(scope="module")
def cartpole():
    from locomimic.cli.runners import build_env

    return build_env("Cartpole", "cpu", {"num_envs": 3}, seed=0)


def test_snapshot_reads_the_shown_worlds_in_one_frame(cartpole):
    from locomimic.viewer.snapshot import SnapshotReader

    env = cartpole
    env.reset()
    for _ in range(3):
        env.step(torch.rand(env.num_envs, env.num_actions) * 2 - 1)
    body_ids = [m.body_id for m in model_meshes(env.scene.mj_model, env.scene.mj_data)[0]]
    frame = SnapshotReader(env, body_ids).read([2, 0], followed=2)
    d = env.sim.data
    np.testing.assert_allclose(frame.body_pos, d.xpos[[2, 0]][:, body_ids].numpy(), atol=1e-6)
    np.testing.assert_allclose(frame.body_quat, d.xquat[[2, 0]][:, body_ids].numpy(), atol=1e-6)
    np.testing.assert_allclose(frame.reward_terms, env.reward_manager.step_reward[2].numpy() / env.step_dt, rtol=1e-5)
    assert frame.episode_time == pytest.approx(float(env.episode_length_buf[2]) * env.step_dt)
    assert frame.velocity_command is None  # Cartpole has no velocity command


class RecordingViewer:
    """A viewer without a screen: it records the sim time of each frame and plays a script of controls."""

    def __init__(self, script: dict[int, dict]):
        self.controls, self.script, self.times = PlayControls(speed=1000.0), script, []

    def show(self, sim_time: float) -> None:
        self.times.append(round(sim_time, 6))
        for key, value in self.script.pop(len(self.times), {}).items():
            setattr(self.controls, key, value)

    def is_open(self) -> bool:
        return len(self.times) < 12

    def close(self) -> None:
        self.closed = True


def test_watch_pauses_steps_once_and_resets(cartpole, monkeypatch):
    from locomimic.viewer.loop import PAUSE_POLL_S

    env = cartpole
    zero = torch.zeros(env.num_envs, env.num_actions)
    # frame 3 pauses and asks for one step; frame 4 (that step's) asks for a reset, after which it stays paused
    viewer = RecordingViewer({3: {"paused": True, "pending_steps": 1}, 4: {"reset": True}})
    polls = []

    def sleep(seconds):  # the loop's pause: the third poll resumes, as a press of the button would
        if viewer.controls.paused:
            polls.append((seconds, len(viewer.times)))
            viewer.controls.paused = len(polls) < 3

    monkeypatch.setattr("locomimic.viewer.loop.time.sleep", sleep)
    stats = watch(env, lambda obs: zero, viewer, steps=8)
    dt = env.step_dt
    expected = [0.0, dt, 2 * dt, 3 * dt, 3 * dt, 4 * dt, 5 * dt, 6 * dt, 7 * dt, 8 * dt]
    np.testing.assert_allclose(viewer.times, expected, atol=1e-9)  # the reset shows the same sim time again
    assert polls == [(PAUSE_POLL_S, 5)] * 3  # paused after the reset's frame: no step, no frame
    assert viewer.closed and "episode/count" in stats
    assert env.episode_length_buf.tolist() == [5] * env.num_envs  # 8 steps, the last 5 after the reset


def test_native_viewer_keys_drive_the_same_controls_and_show_one_world(cartpole, monkeypatch):
    """Space pauses and resumes, the right arrow steps once (pausing), backspace resets; a frame copies the world's
    qpos into the window's data. The window itself is MuJoCo's (a stand-in here: CI has no display)."""
    import contextlib

    from locomimic.viewer.native import KEY_BACKSPACE, KEY_RIGHT, KEY_SPACE, NativeViewer

    class Window:  # what launch_passive returns, as far as the viewer uses it
        def __init__(self, model, data, key_callback):
            self.data, self.key, self.cam, self.synced = data, key_callback, mujoco.MjvCamera(), 0

        def lock(self):
            return contextlib.nullcontext()

        def sync(self):
            self.synced += 1

        def is_running(self):
            return True

        def close(self):
            pass

    monkeypatch.setattr("mujoco.viewer.launch_passive", Window)
    viewer = NativeViewer(cartpole, world=1)
    window, controls = viewer.handle, viewer.controls
    window.key(KEY_SPACE)
    assert controls.paused
    window.key(KEY_SPACE)
    assert not controls.paused
    window.key(KEY_RIGHT)
    assert controls.paused and controls.pending_steps == 1
    window.key(KEY_BACKSPACE)
    assert controls.reset
    cartpole.step(torch.rand(cartpole.num_envs, cartpole.num_actions) * 2 - 1)
    viewer.show(0.25)
    np.testing.assert_array_equal(window.data.qpos, cartpole.sim.data.qpos[1].numpy())
    assert window.data.time == 0.25 and window.synced == 1


def run_play(argv: list[str], monkeypatch) -> int:
    from locomimic.cli import play

    monkeypatch.setattr(sys, "argv", ["locomimic-play", *argv])
    with pytest.raises(SystemExit) as e:
        play.main()
    return e.value.code


def test_unknown_viewer_is_one_line(no_env, monkeypatch, capsys):
    assert run_play(["task=Cartpole", "viewer=vr"], monkeypatch) == 2
    assert capsys.readouterr().err == "locomimic-play: error: viewer='vr': expected one of none, web, native\n"


def test_missing_extra_is_one_line(no_env, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "viser", None)  # import viser fails as where it is not installed
    assert run_play(["task=Cartpole", "viewer=web"], monkeypatch) == 2
    assert capsys.readouterr().err == ('locomimic-play: error: viewer=web needs viser, the viewer extra: '
                                       'pip install -e ".[viewer]"\n')


@needs_viser
def test_port_in_use_is_one_line(no_env, monkeypatch, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert run_play(["task=Cartpole", "viewer=web", f"port={port}"], monkeypatch) == 2
    assert capsys.readouterr().err == (f"locomimic-play: error: port={port}: in use on 127.0.0.1 (another viewer?); "
                                       f"pick a free one, e.g. port={port + 1}\n")


def test_native_viewer_without_display_is_one_line(no_env, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert run_play(["task=Cartpole", "viewer=native"], monkeypatch) == 2
    assert capsys.readouterr().err == ("locomimic-play: error: viewer=native: no display (DISPLAY and WAYLAND_DISPLAY "
                                       "are unset); use viewer=web (a browser) or video=out.mp4\n")


@needs_viser
def test_pose_update_of_16_worlds_is_a_small_part_of_a_step():
    """16 G1 worlds with their ghosts (64 meshes, a pose each per world): env steps with a frame to the viewer after
    each against env steps alone, on the CPU, and the viewer's sender thread's time per frame."""
    from locomimic.cli.runners import build_env
    from locomimic.viewer.web import WebViewer

    env = build_env("Tracking-Flat-G1-Play", "cpu", {"num_envs": 16}, seed=0)
    viewer = WebViewer(env, "127.0.0.1", free_port())
    try:
        viewer.shown.value = 16
        zero = torch.zeros(env.num_envs, env.num_actions)
        env.reset()
        for _ in range(3):  # warm up: the first step compiles, the first frame adds the meshes
            env.step(zero)
            viewer.show(0.0)
        viewer.flush()
        bare, shown = [], []
        for _ in range(3):  # interleaved, so both see the same load of the machine
            for times, show in ((bare, False), (shown, True)):
                for k in range(10):
                    t0 = time.perf_counter()
                    env.step(zero)
                    if show:
                        viewer.show(k * env.step_dt)
                    times.append(time.perf_counter() - t0)
                viewer.flush()
        sent, busy = viewer.frames_sent, viewer.send_seconds
        step, with_viewer = float(np.median(bare)), float(np.median(shown))
        print(f"\n16 worlds, {len(viewer.bodies)} meshes: env step {step * 1e3:.1f} ms, with a frame to the viewer "
              f"{with_viewer * 1e3:.1f} ms (+{100 * (with_viewer / step - 1):.1f} %); sender {busy / sent * 1e3:.2f} ms "
              f"a frame in its own thread")
        assert len(viewer.shown_worlds()) == 16 and len(viewer._handles) == len(viewer.bodies)
        assert sent >= 30  # every frame was sent: the sender kept up with the env
        assert with_viewer < 1.1 * step
    finally:
        viewer.close()


@needs_viser
def test_velocity_tasks_show_each_world_s_command_as_an_arrow():
    """Velocity-Flat-G1: one arrow per shown world, from above its root along the commanded xy velocity turned
    by the base's yaw (the command is in the yaw frame)."""
    from locomimic.cli.runners import build_env
    from locomimic.utils import math as lm
    from locomimic.viewer.web import ARROW_LIFT_M, WebViewer

    env = build_env("Velocity-Flat-G1", "cpu", {"num_envs": 2}, seed=0)
    viewer = WebViewer(env, "127.0.0.1", free_port())
    try:
        viewer.shown.value = 2
        env.reset()
        env.step(torch.zeros(env.num_envs, env.num_actions))
        viewer.show(0.0)
        viewer.flush()
        points = np.asarray(viewer._arrows.points)  # [W, 2, 3]: start, end
        robot = env.scene["robot"].data
        command = env.command_manager.get_command("base_velocity")[:, :2]
        yaw = lm.yaw_from_quat(robot.root_quat_w)
        along = torch.stack([torch.cos(yaw) * command[:, 0] - torch.sin(yaw) * command[:, 1],
                             torch.sin(yaw) * command[:, 0] + torch.cos(yaw) * command[:, 1]], -1)
        offsets = viewer.offsets(2)
        start = robot.root_pos_w.numpy() + offsets + np.array([0.0, 0.0, ARROW_LIFT_M])
        assert points.shape == (2, 2, 3) and float(command.abs().max()) > 0  # some world is told to move
        np.testing.assert_allclose(points[:, 0], start, atol=1e-5)
        np.testing.assert_allclose(points[:, 1, :2] - points[:, 0, :2], along.numpy(), atol=1e-5)
    finally:
        viewer.close()


def _sim_time(browser: Browser) -> float | None:
    match = re.search(r"sim time (\d+\.\d+) s", browser.text())
    return float(match.group(1)) if match else None


def _cart_pixels(image: np.ndarray) -> int:
    """Pixels of the cart's orange (rgba 0.8 0.45 0.1) in the middle of the screen, where the camera looks."""
    h, w, _ = image.shape
    middle = image[h // 4: 3 * h // 4, w // 4: 3 * w // 4].astype(int)
    r, g, b = middle[..., 0], middle[..., 1], middle[..., 2]
    return int(((r - g > 40) & (g - b > 25)).sum())


@needs_viser
@pytest.mark.skipif(find_chromium() is None, reason="needs chromium (Debian: apt-get install chromium)")
def test_web_viewer_in_headless_chromium(tmp_path):
    port = free_port()
    play = subprocess.Popen(
        [sys.executable, "-m", "locomimic.cli.play", "task=Cartpole", "num_envs=2", "viewer=web", f"port={port}",
         "device=cpu"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    try:
        line = play.stdout.readline()
        assert line.strip() == f"viewer: http://127.0.0.1:{port} (Ctrl-C stops)", line + play.stdout.read()[-2000:]
        with Browser() as browser:
            browser.open(f"http://127.0.0.1:{port}")
            first = browser.wait_for(lambda: _sim_time(browser), 60, "the sim time in the GUI")
            browser.wait_for(lambda: _sim_time(browser) > first, 30, "the sim time to advance")
            def drawn():
                image = browser.screenshot()
                Image.fromarray(image).save(tmp_path / "viewer.png")  # the last one, to look at when this fails
                return (image,) if _cart_pixels(image) > 200 else None

            (image,) = browser.wait_for(drawn, 60, "the cart drawn in the middle of the screen")
            assert _cart_pixels(np.full_like(image, image[5, image.shape[1] // 2])) == 0  # not the background's
            assert browser.click_button("Pause")
            browser.wait_for(lambda: "paused" in browser.text(), 10, "the viewer to say it is paused")
            time.sleep(0.5)  # a step under way when the button was pressed ends
            paused_at = _sim_time(browser)
            time.sleep(1.5)
            assert _sim_time(browser) == paused_at  # the sim stopped with the button
            assert browser.click_button("Resume")
            browser.wait_for(lambda: _sim_time(browser) > paused_at, 30, "the sim time to advance again")
        play.send_signal(signal.SIGINT)
        out, _ = play.communicate(timeout=60)
        assert play.returncode == 0, out[-2000:]
        assert "episodes" in out  # the summary of the episodes played
    finally:
        if play.poll() is None:
            os.killpg(play.pid, signal.SIGKILL)
            play.wait()
    with pytest.raises(ProcessLookupError):  # nothing of the play command's process group is left
        os.killpg(play.pid, 0)
    assert not port_in_use("127.0.0.1", port)  # and its port is free again
