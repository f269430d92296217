"""Sim-to-sim: drive the robot in classic MuJoCo with an exported ONNX policy, knowing only the file.

One world on the MuJoCo C engine, no MuJoCo Warp, no torch, no env or manager: the robot comes from
the metadata's MJCF, the PD actuators from its gains, the observation from :mod:`.observations`,
onnxruntime runs at the control rate (``step_dt``) and MuJoCo's position actuators apply the
targets at every physics step. One episode from the start state, until ``seconds`` have passed,
the robot falls (a training termination holds) or, for a tracking policy, the clip ends:

* tracking: the robot starts on the reference's first frame; errors are reported per second and
  over the episode;
* a policy with a command the deploy side fills (the metadata's ``command_layout``, e.g. a velocity
  command): the robot starts from the keyframe ``init`` on flat ground and is given the ``--command``
  schedule (:mod:`.commands`; standing, all zero, without one); the command's tracking errors are reported
  as the motion's are;
* otherwise (the walker): the robot starts from the MJCF's keyframe ``init``; the distance is the
  root's x displacement.
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from locomimic.deploy.commands import CommandSchedule, parse_command
from locomimic.deploy.metadata import MetadataError, open_policy
from locomimic.deploy.metrics import ERROR_UNITS, VELOCITY_ERROR_UNITS, FallDetector, TrackingErrors, VelocityErrors
from locomimic.deploy.motion import BakedReference, ClipReference, MotionFrame, MotionReference, is_training_clip
from locomimic.deploy.observations import DeployState, ObservationBuilder
from locomimic.deploy.robot import DeployRobot
from locomimic.utils.config import ConfigError


class Sim2Sim:
    """A policy file loaded for deployment: :attr:`robot`, :attr:`observations`, the ONNX session and,
    for tracking policies, :attr:`reference`; for a policy with a command layout, :attr:`schedule`."""

    def __init__(self, policy: str | Path, motion: str | Path | None = None, mjcf: str | Path | None = None,
                 command: str | CommandSchedule | None = None):  # fmt: skip
        self.session, self.meta = open_policy(policy)
        meta = self.meta
        if motion is not None and not meta.is_tracking:
            raise ConfigError(f"--motion {motion}: {meta.path} tracks no motion (its metadata has no "
                              f"'anchor_body_name'); run it without --motion")  # fmt: skip
        self.command_name, self.schedule, self.command_ranges = self._schedule(command)
        self.robot = DeployRobot(meta, mjcf)
        self.observations = ObservationBuilder(meta)
        width = self.session.get_inputs()[0].shape[-1]
        if isinstance(width, int) and width != self.observations.dim:
            raise MetadataError(f"{meta.path}: the policy reads {width} observations, metadata field "
                                f"'observation_dims' adds up to {self.observations.dim}")  # fmt: skip
        self.falls = FallDetector(meta)
        self.anchor_body_name = meta.text("anchor_body_name") if meta.is_tracking else None
        self.reference: MotionReference | None = None
        self.tracking_errors: TrackingErrors | VelocityErrors | None = None
        self.error_units: dict[str, str] = {}
        self._inputs = {i.name for i in self.session.get_inputs()}
        if meta.is_tracking:
            self.reference = self._reference(motion)
            self.tracking_errors, self.error_units = TrackingErrors(meta, self.robot), ERROR_UNITS
        elif self.schedule is not None:
            self.tracking_errors, self.error_units = VelocityErrors(self.command_name), VELOCITY_ERROR_UNITS

    def _schedule(self, command) -> tuple[str | None, CommandSchedule | None, np.ndarray | None]:
        """``(command term name, schedule, ranges [C, 2])`` of the command the metadata's ``command_layout``
        says the deploy side fills; all None for a policy without one (then ``command`` must be None)."""
        meta = self.meta
        layouts = meta.json("command_layout") if "command_layout" in meta else {}
        if not layouts:
            if command is not None:
                raise ConfigError(f"--command {getattr(command, 'source', command)}: {meta.path} takes no command "
                                  f"from the deploy side (its metadata has no 'command_layout'); run it without "
                                  f"--command")  # fmt: skip
            return None, None, None
        if len(layouts) != 1:
            raise MetadataError(f"{meta.path}: metadata field 'command_layout' has {len(layouts)} commands "
                                f"({sorted(layouts)}); sim2sim fills one")  # fmt: skip
        (name, layout), = layouts.items()
        if layout.get("type") != "velocity":
            raise MetadataError(f"{meta.path}: metadata field 'command_layout' command {name!r} is of type "
                                f"{layout.get('type')!r}; sim2sim fills 'velocity' commands")  # fmt: skip
        names = tuple(layout.get("names", ()))
        if command is None:
            command = ",".join(f"{n}=0" for n in names)  # stand still
        schedule = command if isinstance(command, CommandSchedule) else parse_command(command, names)
        schedule.checked_against(names, f"{meta.path}'s command {name!r} (metadata field 'command_layout')")
        ranges = np.asarray(layout.get("ranges", [[-np.inf, np.inf]] * len(names)), dtype=float)
        return name, schedule, ranges

    def _reference(self, motion) -> MotionReference:
        meta, robot = self.meta, self.robot
        if not robot.is_floating:
            raise MetadataError(f"{meta.path}: a tracking policy's robot MJCF needs a free joint (its root is written "
                                f"on the reference)")  # fmt: skip
        root = robot.model.body(robot.root_body_id).name
        if motion is not None:
            trained = meta.strings("motion_clips") if "motion_clips" in meta else []
            if trained and not is_training_clip(motion, trained):
                shown = ", ".join(trained[:5]) + (f", ... ({len(trained)} clips)" if len(trained) > 5 else "")
                warnings.warn(f"--motion {motion}: not one of the clips {meta.path.name} was trained on ({shown}); "
                              f"the tracking errors judge a motion it has not seen", stacklevel=2)  # fmt: skip
            names = list(dict.fromkeys((root, self.anchor_body_name, *meta.strings("body_names", "the reference"))))
            return ClipReference(motion, robot.model_joint_names, names, robot.model, robot.step_dt,
                                 model_name=f"robot of {meta.path.name}")
        if "time_step" not in self._inputs:
            trained = meta.props.get("motion_files", "?")
            raise ConfigError(f"{meta.path}: a tracking policy without a baked-in clip needs --motion CLIP "
                              f"(it was trained on {trained})")  # fmt: skip
        reference = BakedReference(self.session, meta, self.observations.dim)
        lacking = [n for n in (root, self.anchor_body_name) if n not in reference.body_names]
        if lacking:
            raise MetadataError(f"{meta.path}: the baked-in clip lacks the bodies {lacking} (metadata field "
                                f"'body_names'); pass --motion CLIP")  # fmt: skip
        return reference

    # ------------------------------------------------------------------ the loop
    def start(self) -> DeployState:
        """The start state: the reference's first frame (tracking), else the keyframe ``init``."""
        robot = self.robot
        robot.reset()
        frame = None
        if self.reference is not None:
            frame = self.reference.at_step(0)
            root = frame.index(robot.model.body(robot.root_body_id).name)
            robot.write_state(frame.body_pos_w[root], frame.body_quat_w[root], frame.body_lin_vel_w[root],
                              frame.body_ang_vel_w[root], frame.joint_pos, frame.joint_vel)  # fmt: skip
        state = DeployState(robot, frame, np.zeros(len(robot.joint_names)), self.anchor_body_name)
        self.give_commands(state, 0)
        return state

    def give_commands(self, state: DeployState, step: int) -> None:
        """The scheduled command at control step ``step`` into ``state`` (a policy with a command layout)."""
        if self.schedule is not None:
            state.commands[self.command_name] = self.schedule.at(step * self.robot.step_dt)

    def act(self, state: DeployState, step: int) -> np.ndarray:
        """The policy's action ``[A]`` for ``state`` (a baked-in clip's model also gets its ``time_step``)."""
        feeds = {"obs": self.observations.compute(state)[None]}
        if "time_step" in self._inputs:
            feeds["time_step"] = np.array([[self.reference.frame_of(step)]], dtype=np.float32)
        return self.session.run(["actions"], feeds)[0][0].astype(np.float64)

    def run(self, seconds: float = 10.0, video: str | Path | None = None) -> dict[str, Any]:
        """One episode of at most ``seconds`` (at least one control step); returns the report (see
        :func:`format_report`). ``video`` (an MP4) is written beside itself and renamed when the episode ends,
        so an episode that fails or is interrupted leaves none."""
        robot, t0 = self.robot, time.perf_counter()
        if not (math.isfinite(seconds) and seconds >= robot.step_dt * (1 - 1e-9)):
            raise ConfigError(f"--seconds {seconds:g}: expected at least one control step of {self.meta.path} "
                              f"({robot.step_dt:g} s)")  # fmt: skip
        if video is not None and Path(video).suffix.lower() != ".mp4":
            raise ConfigError(f"--video={str(video)!r}: expected a .mp4 file")
        steps = int(round(seconds / robot.step_dt))
        ended_by = "time"
        if self.reference is not None and self.reference.num_steps < steps:
            steps, ended_by = self.reference.num_steps, "clip_end"
        state = self.start()
        x0 = float(robot.root_pos_w[0])
        errors: list[dict[str, float]] = []
        done = 0
        with contextlib.ExitStack() as outputs:
            recorder = None
            if video is not None:
                recorder = outputs.enter_context(_Recorder(robot, Path(video)))
            for k in range(steps):
                self.give_commands(state, k)
                action = self.act(state, k)
                robot.step(action)
                done = k + 1
                if self.tracking_errors is not None:
                    errors.append(self.tracking_errors(state))
                if recorder is not None:
                    recorder.frame(k, state.reference)
                fell = self.falls(state)
                if fell:
                    ended_by = fell[0]
                    break
                state.last_action = action
                if self.reference is not None:
                    state.reference = self.reference.at_step(k + 1)
        report: dict[str, Any] = {
            "policy": str(self.meta.path), "seconds": float(seconds), "episode_steps": done,
            "episode_s": done * robot.step_dt, "falls": int(ended_by not in ("time", "clip_end")), "ended_by": ended_by,
            "distance_m": float(robot.root_pos_w[0]) - x0, "step_dt": robot.step_dt,
            "physics_dt": float(robot.model.opt.timestep), "decimation": robot.decimation,
            "unchecked_terminations": self.falls.unchecked, "wall_s": round(time.perf_counter() - t0, 2),
        }  # fmt: skip
        if self.reference is not None:
            report["motion"] = self.reference.source
        if self.schedule is not None:
            report["command"] = self.schedule.source
            given = self.schedule.values[self.schedule.times < done * robot.step_dt - 1e-9]
            outside = (given < self.command_ranges[:, 0] - 1e-9) | (given > self.command_ranges[:, 1] + 1e-9)
            report["command_outside_ranges"] = [n for n, o in zip(self.schedule.names, outside.any(0)) if o]
        if self.tracking_errors is not None:
            units = self.error_units
            # the episode mean leaves out the step that ended it, as locomimic-eval counts (its world resets there)
            counted = errors[:-1] if len(errors) > 1 else errors
            report["tracking"] = {k: float(np.mean([e[k] for e in counted])) for k in units}
            report["tracking_units"] = dict(units)
            per = int(round(1.0 / robot.step_dt))
            report["tracking_per_second"] = [
                {k: float(np.mean([e[k] for e in errors[i : i + per]])) for k in units}
                for i in range(0, len(errors), per)
            ]
        if video is not None:
            report["video"] = str(video)
        return report


def run_sim2sim(policy: str | Path, motion: str | Path | None = None, seconds: float = 10.0,
                video: str | Path | None = None, mjcf: str | Path | None = None,
                command: str | CommandSchedule | None = None) -> dict[str, Any]:  # fmt: skip
    """Load ``policy`` and run one episode (see :class:`Sim2Sim`); returns the report."""
    return Sim2Sim(policy, motion, mjcf, command).run(seconds, video)


def format_report(r: dict[str, Any]) -> str:
    lines = [
        f"policy       {r['policy']}",
        f"physics      {r['physics_dt'] * 1e3:g} ms x {r['decimation']} = {r['step_dt'] * 1e3:g} ms control step",
        f"episode      {r['episode_s']:.2f} s of {r['seconds']:g} s ({r['episode_steps']} steps), "
        f"ended by {r['ended_by']}",
        f"falls        {r['falls']}",
        f"distance     {r['distance_m']:.3f} m (root x)",
    ]
    if r["unchecked_terminations"]:
        lines.append(f"not checked  {', '.join(r['unchecked_terminations'])}")
    if "motion" in r:
        lines.append(f"motion       {r['motion']}")
    if "command" in r:
        lines.append(f"command      {r['command']}")
        if r["command_outside_ranges"]:
            lines.append(f"             outside the training ranges: {', '.join(r['command_outside_ranges'])}")
    if "tracking" in r:
        units = r.get("tracking_units", ERROR_UNITS)
        keys = list(units)
        short = [k.removeprefix("error_") for k in keys]
        lines.append("second  " + "  ".join(f"{s:>12}" for s in short))
        for i, row in enumerate(r["tracking_per_second"]):
            lines.append(f"{i:>6}  " + "  ".join(f"{row[k]:>12.4f}" for k in keys))
        lines.append("  mean  " + "  ".join(f"{r['tracking'][k]:>12.4f}" for k in keys))
        lines.append("units   " + "  ".join(f"{units[k]:>12}" for k in keys))
        lines.append("(mean: every step but the one that ended the episode, as locomimic-eval counts)")
    if "video" in r:
        lines.append(f"video        {r['video']}")
    return "\n".join(lines)


class _Recorder:
    """An MP4 of the episode at ``path``, a side view following the robot's root (at most 50 frames a second),
    with the reference drawn beside the robot as a translucent ghost (tracking); a context manager that closes it."""

    def __init__(self, robot: DeployRobot, path: Path, width: int = 640, height: int = 480):
        import mujoco

        from locomimic.utils.gl import GHOST_RGBA, gl_backend, offscreen_renderer
        from locomimic.utils.video import VideoWriter

        gl_backend()
        self._mujoco, self._ghost_rgba = mujoco, GHOST_RGBA  # imported here: the deploy command stays light
        self.robot = robot
        self.every = max(1, int(round(0.02 / robot.step_dt)))
        self.renderer = offscreen_renderer(robot.model, width, height)
        self.camera = mujoco.MjvCamera()
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 3.5, 90.0, -10.0
        self.ghost = mujoco.MjData(robot.model)  # the reference's pose, drawn, never simulated
        self._option, self._perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
        self.writer = VideoWriter(path, fps=1.0 / (robot.step_dt * self.every), field="--video")

    def frame(self, step: int, reference: MotionFrame | None = None) -> None:
        mujoco = self._mujoco
        if step % self.every:
            return
        self.camera.lookat[:] = self.robot.root_pos_w
        self.renderer.update_scene(self.robot.data, self.camera)
        if reference is not None:  # the moving bodies of a second pose, added to the scene and tinted
            model, scene = self.robot.model, self.renderer.scene
            self.ghost.qpos[:] = self.robot.reference_qpos(reference)
            mujoco.mj_kinematics(model, self.ghost)
            first = scene.ngeom
            mujoco.mjv_addGeoms(model, self.ghost, self._option, self._perturb, mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
            for i in range(first, scene.ngeom):
                scene.geoms[i].rgba[:] = self._ghost_rgba
        self.writer.append(self.renderer.render())

    def __enter__(self) -> _Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.writer.__exit__(*exc)  # the video whole, or none when the episode was interrupted
        self.renderer.close()
