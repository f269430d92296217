"""Motion clip files: the NPZ format the tracking task reads and the retargeted LAFAN1 G1 CSV.

The NPZ layout is BeyondMimic's / mjlab's (``fps, joint_pos, joint_vel, body_pos_w, body_quat_w,
body_lin_vel_w, body_ang_vel_w``) plus ``joint_names`` and ``body_names``, so files from either side
load here and ours load there. Names make a file self-describing: :func:`load_npz` selects and
reorders joints and bodies by name, so a file written with another body order loads to the same
arrays. Files of other tools (no names, the whole ``qpos`` in ``joint_pos``, ``xyzw`` quaternions)
are read and checked by :mod:`locomimic.motions.layout`. Every problem with a file is a
:class:`MotionFormatError` naming the file, the field and what was expected.

Reading and validating a file is core code (:mod:`locomimic.deploy.motion_file` and
:mod:`locomimic.deploy.motion_layout`, re-exported here), so ``locomimic-deploy --motion`` reads a clip
exactly as training does, without torch.
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from locomimic.deploy.frames import xyzw_to_wxyz
from locomimic.deploy.motion_file import (  # noqa: F401  (re-exported: the training side's names)
    ARRAY_FIELDS,
    BODY_FIELDS,
    JOINT_FIELDS,
    QUAT_NORM_TOL,
    MotionFormatError,
    read_arrays,
    select_arrays,
    validate_arrays,
)
from locomimic.deploy.motion_layout import MotionLayout, read_motion_file

#: Columns of a retargeted LAFAN1 G1 CSV row: root xyz, root quat x y z w, 29 joint angles (G1 order).
CSV_NUM_JOINTS = 29
CSV_NUM_COLUMNS = 3 + 4 + CSV_NUM_JOINTS


@dataclass(kw_only=True)
class MotionClip:
    """One motion at a fixed frame rate, in the world frame; quaternions ``wxyz``.

    Empty ``joint_names`` / ``body_names`` mean the source carried no names (a bare BeyondMimic file).
    """

    fps: float
    joint_names: list[str]
    body_names: list[str]
    joint_pos: np.ndarray  # [T, J] float32
    joint_vel: np.ndarray  # [T, J]
    body_pos_w: np.ndarray  # [T, B, 3]
    body_quat_w: np.ndarray  # [T, B, 4] wxyz
    body_lin_vel_w: np.ndarray  # [T, B, 3]
    body_ang_vel_w: np.ndarray  # [T, B, 3]
    layout: MotionLayout | None = field(default=None, compare=False, repr=False)
    """How :func:`load_npz` read the file (None for a clip built in memory)."""

    @property
    def num_frames(self) -> int:
        return int(self.joint_pos.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    def frame_range(self, start: int, end: int) -> MotionClip:
        """Frames ``start .. end - 1`` of this clip (``0 <= start < end <= num_frames``), as a clip of its own."""
        if not 0 <= start < end <= self.num_frames:
            raise ValueError(f"frame_range: expected 0 <= start < end <= {self.num_frames}, found [{start}, {end}]")
        frames = {f: getattr(self, f)[start:end] for f in ARRAY_FIELDS}
        return MotionClip(fps=self.fps, joint_names=self.joint_names, body_names=self.body_names, layout=self.layout,
                          **frames)

    def select(self, joint_names: Sequence[str] | None = None, body_names: Sequence[str] | None = None,
               source: str = "<clip>") -> MotionClip:
        """This clip restricted to and reordered as the requested names (see :func:`load_npz`)."""
        arrays = {f: np.asarray(getattr(self, f)) for f in ARRAY_FIELDS}
        arrays["fps"] = np.asarray(self.fps)
        if self.joint_names:
            arrays["joint_names"] = np.asarray(self.joint_names)
        if self.body_names:
            arrays["body_names"] = np.asarray(self.body_names)
        return _clip_from_arrays(arrays, source, joint_names, body_names)


def save_npz(clip: MotionClip, path: str | Path) -> Path:
    """Validate ``clip`` and write it to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    arrays = {f: np.asarray(getattr(clip, f), dtype=np.float32) for f in ARRAY_FIELDS}
    arrays["fps"] = np.asarray([clip.fps], dtype=np.float64)  # BeyondMimic stores fps as a 1-element array
    if clip.joint_names:
        arrays["joint_names"] = np.asarray(list(clip.joint_names), dtype=str)
    if clip.body_names:
        arrays["body_names"] = np.asarray(list(clip.body_names), dtype=str)
    validate_arrays(arrays, str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp makes it private; a clip is data to share
        with os.fdopen(fd, "wb") as f:  # a file object: np.savez would otherwise append ".npz" to the name
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_npz(path: str | Path, joint_names: Sequence[str] | None = None, body_names: Sequence[str] | None = None,
             quat_order: str = "auto", check_kinematics: bool = True,
             robot: Callable[[], tuple[mujoco.MjModel, str]] | None = None) -> MotionClip:
    """Read, validate and check a motion NPZ; optionally select/reorder joints and bodies by name.

    The file's layout is detected and its forward kinematics checked on every frame (see
    :mod:`locomimic.motions.layout`); ``quat_order`` (``auto``, ``wxyz``, ``xyzw``) says how its
    quaternions are stored when the file does not. A requested name the file lacks fails. A file
    without names is accepted with a warning when the requested count matches its arrays (the order
    is then trusted; checked where the counts are the G1's). ``robot`` gives ``(model, name)`` of the
    robot being trained, which checks a file whose joint names are neither the G1's nor MyoFullBody's.
    """
    from locomimic.motions.layout import training_model

    robot_for = training_model if robot is None else functools.partial(training_model, robot=robot)
    read = read_motion_file(path, robot_for, joint_names, body_names, quat_order, check_kinematics)
    return MotionClip(fps=read.fps, joint_names=read.joint_names, body_names=read.body_names, layout=read.layout,
                      **read.arrays)


def load_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a retargeted LAFAN1 G1 CSV (no header; one frame a row).

    Returns ``root_pos [T, 3]``, ``root_quat [T, 4]`` (**wxyz**, converted from the file's xyzw and
    normalized; a norm more than :data:`QUAT_NORM_TOL` from 1 is refused, naming the line) and ``joint_pos [T, 29]`` in the G1 joint order, all float64.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise MotionFormatError(f"{source}: motion file not found")
    rows, lines = [], []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise MotionFormatError(f"{source}: expected a UTF-8 text CSV, found bytes that are not ({e.reason} at "
                                f"byte {e.start})") from None
    for lineno, line in enumerate(text.split("\n"), start=1):
        line = line.strip()
        if not line:
            continue
        cells = line.split(",")
        if len(cells) != CSV_NUM_COLUMNS:
            raise MotionFormatError(
                f"{source}:{lineno}: expected {CSV_NUM_COLUMNS} columns (root xyz, root quat xyzw, "
                f"{CSV_NUM_JOINTS} joints), found {len(cells)}"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError as e:
            raise MotionFormatError(f"{source}:{lineno}: not a number ({e})") from e
        lines.append(lineno)
    if not rows:
        raise MotionFormatError(f"{source}: expected at least 1 frame, found an empty file")
    table = np.asarray(rows, dtype=np.float64)
    bad = ~np.isfinite(table).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        col = int(np.argmax(~np.isfinite(table[i])))
        raise MotionFormatError(
            f"{source}:{lines[i]}: expected finite values, found {table[i, col]} in column {col + 1}"
        )
    quat_xyzw = table[:, 3:7]
    norm = np.linalg.norm(quat_xyzw, axis=1)
    off = np.abs(norm - 1.0) > QUAT_NORM_TOL  # rounding of printed digits is normalised; more is a wrong file
    if off.any():
        i = int(np.argmax(off))
        raise MotionFormatError(
            f"{source}:{lines[i]}: expected a unit root quaternion (columns 4-7, |q| within {QUAT_NORM_TOL:g} of 1), "
            f"found |q| = {norm[i]:.4g}"
        )
    root_quat = xyzw_to_wxyz(quat_xyzw) / norm[:, None]
    return table[:, 0:3].copy(), root_quat, table[:, 7:].copy()


def _clip_from_arrays(arrays: dict[str, np.ndarray], source: str, joint_names: Sequence[str] | None,
                      body_names: Sequence[str] | None) -> MotionClip:
    selected, joints, bodies = select_arrays(arrays, source, joint_names, body_names)
    return MotionClip(fps=float(np.asarray(arrays["fps"]).reshape(())), joint_names=joints, body_names=bodies,
                      **selected)
