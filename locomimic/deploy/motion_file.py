"""Motion NPZ files: their arrays, the validation every clip passes, and selection of joints and bodies by name.

The layout is BeyondMimic's / mjlab's (``fps, joint_pos, joint_vel, body_pos_w, body_quat_w, body_lin_vel_w,
body_ang_vel_w``) plus ``joint_names`` and ``body_names``. It lives in the core, beside the deployment that
reads clips without torch, so that training (``locomimic.motions``, which re-exports it) and
``locomimic-deploy --motion`` read a file through the same functions and refuse it with the same line.
Files of other tools and the forward-kinematics check are :mod:`.motion_layout`'s. Every problem with a
file is a :class:`MotionFormatError` naming the file, the field and what was expected.
"""

from __future__ import annotations

import math
import re
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import Sequence

import numpy as np

from locomimic.utils.config import ConfigError

#: Data arrays of a clip, in file order; each is ``[T, ...]``.
ARRAY_FIELDS = ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")
JOINT_FIELDS = ("joint_pos", "joint_vel")
BODY_FIELDS = ("body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")
_TRAILING = {"body_pos_w": 3, "body_quat_w": 4, "body_lin_vel_w": 3, "body_ang_vel_w": 3}
QUAT_NORM_TOL = 1e-3
"""Largest ``| |q| - 1 |`` of a stored quaternion: rounding of printed or float32 values, not a wrong file."""


class MotionFormatError(ConfigError):
    """A motion file (or clip) that cannot be used; the message names the file, field and problem."""


_FRAME_RANGE = re.compile(r"^(.*)\[(\d+):(\d+)\]$")


def clip_name(file: str, frames: tuple[int, int] | None = None) -> str:
    """A dataset clip's name: its file, and ``[start:end]`` for frames ``start .. end - 1`` of it."""
    return file if frames is None else f"{file}[{frames[0]}:{frames[1]}]"


def split_clip_name(text: str) -> tuple[str, tuple[int, int] | None]:
    """``walk.npz[100:400]`` -> ``("walk.npz", (100, 400))``; a name without a range -> ``(text, None)``."""
    m = _FRAME_RANGE.match(text)
    return (text, None) if m is None else (m.group(1), (int(m.group(2)), int(m.group(3))))


def read_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of an NPZ file, as stored (no checks); a missing, truncated or corrupt file is refused."""
    path = Path(path)
    if not path.is_file():
        raise MotionFormatError(f"{path}: motion file not found")
    with open(path, "rb") as f:
        if f.read(4) not in (b"PK\x03\x04", b"PK\x05\x06"):  # np.load would read a .npy, or try pickle
            raise MotionFormatError(f"{path}: not a readable NPZ file (expected a zip archive of .npy arrays)")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise MotionFormatError(f"{path}: not a readable NPZ file ({e})") from None


def validate_arrays(arrays: dict[str, np.ndarray], source: str) -> None:
    """Raise a :class:`MotionFormatError` naming the field unless ``arrays`` hold a valid clip (names optional)."""
    missing = [k for k in ("fps",) + ARRAY_FIELDS if k not in arrays]
    if missing:
        raise MotionFormatError(
            f"{source}: missing field(s) {', '.join(missing)} (expected {', '.join(('fps',) + ARRAY_FIELDS)})"
        )

    fps = np.asarray(arrays["fps"])
    if fps.size != 1 or not np.issubdtype(fps.dtype, np.number):
        raise MotionFormatError(f"{source}: field fps: expected one number, found shape {fps.shape} dtype {fps.dtype}")
    fps_value = float(fps.reshape(()))
    if not math.isfinite(fps_value) or fps_value <= 0:
        raise MotionFormatError(f"{source}: field fps: expected a finite value > 0, found {fps_value}")

    for k in ARRAY_FIELDS:
        if not np.issubdtype(arrays[k].dtype, np.floating):
            raise MotionFormatError(f"{source}: field {k}: expected a floating dtype, found {arrays[k].dtype}")
    joint_pos = arrays["joint_pos"]
    if joint_pos.ndim != 2 or joint_pos.shape[0] < 1:
        raise MotionFormatError(f"{source}: field joint_pos: expected shape [T>=1, J], found {joint_pos.shape}")
    T, J = joint_pos.shape
    B = arrays["body_pos_w"].shape[1] if arrays["body_pos_w"].ndim == 3 else None
    expected = {"joint_pos": (T, J), "joint_vel": (T, J)}
    expected.update({k: (T, B, n) for k, n in _TRAILING.items()})
    for k, shape in expected.items():
        if arrays[k].shape != shape:
            want = "[" + ", ".join("B" if s is None else str(s) for s in shape) + "]"
            raise MotionFormatError(
                f"{source}: field {k}: expected shape {want} (T={T}, J={J} from joint_pos), "
                f"found {list(arrays[k].shape)}"
            )
    for k in ARRAY_FIELDS:
        finite = np.isfinite(arrays[k])
        if not finite.all():
            frame = int(np.argmax(~finite.reshape(T, -1).all(axis=1)))
            raise MotionFormatError(f"{source}: field {k}: expected finite values, found non-finite at frame {frame}")
    norm = np.linalg.norm(arrays["body_quat_w"].astype(np.float64), axis=-1)  # [T, B]
    if (np.abs(norm - 1.0) > QUAT_NORM_TOL).any():
        frame, body = np.unravel_index(int(np.argmax(np.abs(norm - 1.0))), norm.shape)
        raise MotionFormatError(
            f"{source}: field body_quat_w: expected unit quaternions (|q| within {QUAT_NORM_TOL} of 1), "
            f"found |q| = {norm[frame, body]:.4g} at frame {frame}, body {body}"
        )

    for key, count in (("joint_names", J), ("body_names", B)):
        if key not in arrays:
            continue
        names = arrays[key]
        if names.ndim != 1 or names.dtype.kind != "U":
            raise MotionFormatError(
                f"{source}: field {key}: expected a 1-D array of strings, found shape {names.shape} dtype {names.dtype}"
            )
        if len(names) != count:
            raise MotionFormatError(
                f"{source}: field {key}: expected {count} names (from the data arrays), found {len(names)}"
            )
        unique, counts = np.unique(names, return_counts=True)
        if (counts > 1).any():
            raise MotionFormatError(
                f"{source}: field {key}: expected unique names, found duplicates {unique[counts > 1].tolist()}"
            )


def select_arrays(arrays: dict[str, np.ndarray], source: str, joint_names: Sequence[str] | None = None,
                  body_names: Sequence[str] | None = None) -> tuple[dict[str, np.ndarray], list[str], list[str]]:
    """Validate ``arrays`` and keep the requested joints and bodies, in the requested order.

    Returns the :data:`ARRAY_FIELDS` as contiguous float32 and the joint and body names they end up with
    (empty for an axis the file left unnamed and the caller did not name). A requested name the file
    lacks fails; a file without names is accepted with a warning when the requested count matches.
    """
    validate_arrays(arrays, source)
    file_joints = arrays["joint_names"].tolist() if "joint_names" in arrays else None
    file_bodies = arrays["body_names"].tolist() if "body_names" in arrays else None
    joint_idx, joints = _name_index(file_joints, joint_names, arrays["joint_pos"].shape[1], "joint_names", source)
    body_idx, bodies = _name_index(file_bodies, body_names, arrays["body_pos_w"].shape[1], "body_names", source)
    out = {}
    for k in ARRAY_FIELDS:
        a = np.asarray(arrays[k], dtype=np.float32)
        idx = joint_idx if k in JOINT_FIELDS else body_idx
        out[k] = np.ascontiguousarray(a if idx is None else a[:, idx])
    return out, joints, bodies


def _name_index(file_names: list[str] | None, requested: Sequence[str] | None, count: int, key: str,
                source: str) -> tuple[np.ndarray | None, list[str]]:
    """Indices that select ``requested`` from the file's axis, and the names that axis ends up with."""
    if requested is None:
        return None, list(file_names or [])
    requested = [str(n) for n in requested]
    if len(set(requested)) != len(requested):
        raise MotionFormatError(f"{source}: requested {key} contain duplicates")
    if file_names is None:
        if len(requested) != count:
            raise MotionFormatError(
                f"{source}: field {key}: the file has no names and {count} entries, "
                f"expected {len(requested)} as requested"
            )
        warnings.warn(
            f"{source}: no {key} stored; trusting that its {count} entries follow the requested order",
            stacklevel=3
        )
        return None, requested
    lookup = {n: i for i, n in enumerate(file_names)}
    missing = [n for n in requested if n not in lookup]
    if missing:
        raise MotionFormatError(
            f"{source}: field {key}: requested name(s) {missing} not in the file (found {file_names})"
        )
    return np.asarray([lookup[n] for n in requested], dtype=np.int64), requested
