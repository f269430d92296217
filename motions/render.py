"""Render a motion clip offscreen to an MP4 or to PNG frames, with an optional translucent ghost.

The robot is the one the clip's joint names are for (:func:`locomimic.motions.layout`'s choice): the
G1, or MyoFullBody (either variant).

The OpenGL backend is :func:`locomimic.utils.gl.gl_backend`'s (EGL or OSMesa, probed when
``MUJOCO_GL`` is unset), without shadows and multisampling (:func:`locomimic.utils.gl.offscreen_renderer`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from locomimic.deploy.kinematics import posed_frames
from locomimic.motions.formats import MotionClip, load_npz
from locomimic.utils.files import atomic_path
from locomimic.utils.gl import GHOST_RGBA, offscreen_renderer
from locomimic.utils.video import VideoWriter

GHOST_PREFIX = "ghost/"
CAMERA_DISTANCE = 2.8
CAMERA_AZIMUTH = 135.0
"""Degrees about world z; the walk goes along +x, so this looks on from ahead and to the robot's right."""
CAMERA_ELEVATION = -15.0
VIDEO_SUFFIXES = (".mp4", ".gif")
CAMERA_SMOOTHING_S = 0.5
"""The camera follows the pelvis averaged over this window, so the sway does not shake the view."""


@dataclass(frozen=True)
class _Robot:
    """What the renderer needs of a robot: its specs (with and without floor), root and joint names."""

    name: str
    scene_spec: Callable[[], mujoco.MjSpec]
    spec: Callable[[], mujoco.MjSpec]
    root_joint: str
    root_body: str
    joint_names: tuple[str, ...]


def _robot_for(clip: MotionClip) -> _Robot:
    """The robot of a clip, by its joint names (a clip without names is a G1's)."""
    from locomimic.motions.layout import KINEMATIC_MODELS, MODEL_NAME, _kinematic_model_for

    name = _kinematic_model_for(clip.joint_names or None)
    if name == MODEL_NAME:
        from locomimic.robots import unitree_g1 as g1

        return _Robot(name, lambda: g1.g1_scene_spec(with_actuators=False), lambda: g1.g1_spec(with_actuators=False),
                      "floating_base_joint", g1.ROOT_BODY_NAME, g1.JOINT_NAMES)
    from locomimic.robots import myofullbody as mf

    variant = KINEMATIC_MODELS[name]
    return _Robot(name, lambda: mf.myofullbody_scene_spec(variant), lambda: mf.myofullbody_spec(variant),
                  mf.ROOT_JOINT_NAME, mf.ROOT_BODY_NAME, mf.joint_names(variant))


def _render_model(robot: _Robot, with_ghost: bool) -> mujoco.MjModel:
    spec = robot.scene_spec()
    if with_ghost:
        ghost = robot.spec()
        for geom in ghost.geoms:
            geom.material = ""
            geom.rgba = GHOST_RGBA
            geom.contype = geom.conaffinity = 0
        spec.attach(ghost, prefix=GHOST_PREFIX, frame=spec.worldbody.add_frame())
    return spec.compile()


def _fill_qpos(qpos: np.ndarray, model: mujoco.MjModel, robot: _Robot, clip: MotionClip, prefix: str = "") -> None:
    """Write the clip's root and joints into ``qpos [T, nq]`` for the robot named with ``prefix``.

    A clip shorter than ``T`` holds its last frame.
    """
    t = np.minimum(np.arange(len(qpos)), clip.num_frames - 1)
    joint_names = clip.joint_names or list(robot.joint_names)  # a file without names is in G1 order
    unknown = [n for n in joint_names if n not in robot.joint_names]
    if unknown:
        raise ValueError(f"render_clip: the clip's joints {unknown} are not {robot.name} joints {list(robot.joint_names)}")
    root = _root_index(clip, robot)
    free = model.joint(f"{prefix}{robot.root_joint}").qposadr[0]
    qpos[:, free: free + 3] = clip.body_pos_w[t, root]
    qpos[:, free + 3: free + 7] = clip.body_quat_w[t, root]
    for j, name in enumerate(joint_names):
        qpos[:, model.joint(prefix + name).qposadr[0]] = clip.joint_pos[t, j]


def _root_index(clip: MotionClip, robot: _Robot) -> int:
    if not clip.body_names:
        return 0  # a file without names starts with the root, as BeyondMimic's do
    if robot.root_body not in clip.body_names:
        raise ValueError(
            f"render_clip: the clip has no {robot.root_body!r} body to place the robot; bodies: {clip.body_names}"
        )
    return clip.body_names.index(robot.root_body)


def _frame_indices(clip: MotionClip, fps: float, frames: Sequence[int] | None) -> np.ndarray:
    if frames is not None:
        return np.asarray(frames, dtype=np.int64)
    times = np.arange(0.0, clip.duration + 1e-9, 1.0 / fps)
    return np.minimum(np.round(times * clip.fps).astype(np.int64), clip.num_frames - 1)


def _as_clip(clip_or_path: MotionClip | str | Path) -> MotionClip:
    return clip_or_path if isinstance(clip_or_path, MotionClip) else load_npz(clip_or_path)


def render_clip(
    clip_or_path: MotionClip | str | Path,
    out_path: str | Path,
    width: int = 640,
    height: int = 480,
    fps: float | None = None,
    ghost: MotionClip | str | Path | None = None,
    frames: Sequence[int] | None = None,
) -> Path:
    """Render a clip (G1 or MyoFullBody) with a camera following the root; returns what was written.

    ``out_path`` ending in ``/`` (or naming a folder, or without suffix) writes ``frame_00000.png, ...``
    into that folder; ending in ``.png`` it writes that one file for a single frame, else
    ``<stem>_00000.png, ...`` beside it; ``.mp4`` and ``.gif`` are videos (:class:`~locomimic.utils.video.VideoWriter`:
    streamed, the file appears whole).
    ``fps`` (default: the clip's) resamples by picking the nearest clip frame; ``frames`` picks clip
    frame indices directly. ``ghost`` draws a second clip of the same robot as a translucent blue one (e.g.
    the reference next to a policy's rollout); it is indexed by the same frames.
    """
    clip = _as_clip(clip_or_path)
    ghost_clip = None if ghost is None else _as_clip(ghost)
    fps = float(fps or clip.fps)
    indices = _frame_indices(clip, fps, frames)
    if len(indices) == 0 or indices.min() < 0 or indices.max() >= clip.num_frames:
        raise ValueError(f"render_clip: frames must index the clip's {clip.num_frames} frames, got {indices.tolist()}")

    robot = _robot_for(clip)
    model = _render_model(robot, ghost_clip is not None)
    qpos = np.repeat(model.qpos0[None], clip.num_frames, 0)  # [T, nq]
    _fill_qpos(qpos, model, robot, clip)
    if ghost_clip is not None:
        _fill_qpos(qpos, model, robot, ghost_clip, GHOST_PREFIX)

    root = _root_index(clip, robot)
    window = max(1, int(round(CAMERA_SMOOTHING_S * clip.fps)))
    kernel = np.ones(window) / window
    padded = np.pad(clip.body_pos_w[:, root], ((window // 2, window - 1 - window // 2), (0, 0)), mode="edge")
    lookat = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(3)], axis=-1)  # [T, 3]

    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = CAMERA_DISTANCE, CAMERA_AZIMUTH, CAMERA_ELEVATION
    def images() -> Iterator[np.ndarray]:  # one frame at a time: a minute of 640 x 480 frames is 2.8 GB
        with offscreen_renderer(model, width, height) as renderer:
            for i, data in zip(indices, posed_frames(model, qpos[indices])):
                camera.lookat[:] = lookat[i]
                renderer.update_scene(data, camera)
                yield renderer.render()

    return _write(images(), len(indices), Path(out_path), output_is_folder(out_path), fps)


def output_is_folder(out_path: str | Path) -> bool:
    """Whether :func:`render_clip` writes PNG frames into ``out_path`` (a folder) rather than one file."""
    return str(out_path).endswith(("/", os.sep)) or Path(out_path).is_dir() or not Path(out_path).suffix


def _write_pngs(images: Iterable[np.ndarray], folder: Path, stem: str) -> Path:
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    for k, image in enumerate(images):
        Image.fromarray(image).save(folder / f"{stem}_{k:05d}.png")
    return folder


def _write(images: Iterable[np.ndarray], count: int, out: Path, is_folder: bool, fps: float) -> Path:
    if is_folder:
        return _write_pngs(images, out, "frame")
    if out.suffix.lower() == ".png":
        if count == 1:
            from PIL import Image

            with atomic_path(out) as tmp:
                Image.fromarray(next(iter(images))).save(tmp)
            return out
        return _write_pngs(images, out.parent, out.stem)
    with VideoWriter(out, fps, suffixes=VIDEO_SUFFIXES, field="render") as video:
        for image in images:
            video.append(image)
    return out
