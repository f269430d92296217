"""GMR (General Motion Retargeting) pickles: a reader that runs no code, their check, and their conversion.

GMR (github.com/YanjieZe/GMR), the retargeter most G1 users run, saves a clip as one pickled dict:

- ``fps``: frames per second;
- ``root_pos [T, 3]``: the root (pelvis) position, world frame;
- ``root_rot [T, 4]``: the root quaternion, **xyzw** (converted to wxyz here, once);
- ``dof_pos [T, 29]``: joint angles, the G1's joints in ``JOINT_NAMES`` order (the CSV's order);
- ``local_body_pos [T, B, 3]`` or None: body positions by forward kinematics with the root at the
  origin, unrotated; ``link_body_list``: their ``B`` names, or None.

The conversion keeps the root and the joints, recomputes every body pose by forward kinematics and
derives the velocities (:func:`locomimic.motions.convert.clip_from_qpos`, as for a CSV). The stored
``local_body_pos`` only checks the joint columns: the G1's forward kinematics from ``dof_pos`` must put
every stored body of the G1 within ``FK_POS_TOLERANCE`` of it, so a file whose columns are in another
order, or that was retargeted to another robot, is refused instead of converted to an impossible clip.
Other keys are ignored (``locomimic-motion info`` lists them).

Unpickling can run any function the file names. :func:`read_gmr` unpickles with :class:`_ArraysOnly`,
whose ``find_class`` gives only what numpy arrays and plain values need and refuses every other global
before anything is called, in one line naming the file and the global. Reading needs numpy alone, so a
bad file is refused before torch is imported.
"""

from __future__ import annotations

import codecs
import io
import pickle
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from locomimic.deploy.frames import wxyz_to_xyzw, xyzw_to_wxyz
from locomimic.deploy.kinematics import clip_forward_kinematics
from locomimic.deploy.motion_file import QUAT_NORM_TOL, MotionFormatError
from locomimic.deploy.motion_layout import FK_POS_TOLERANCE

REQUIRED_KEYS = ("fps", "root_pos", "root_rot", "dof_pos")
OPTIONAL_KEYS = ("local_body_pos", "link_body_list")
LAYOUT = "fps, root_pos, root_rot (xyzw), dof_pos, local_body_pos, link_body_list"
PICKLE_SUFFIXES = (".pkl", ".pickle")
GMR_ORDER = "GMR's order"
TILT_LIMIT = np.cos(np.deg2rad(60.0))
"""A root whose z axis is more than 60 degrees from world up counts as tilted (the quaternion-order hint)."""

try:  # numpy >= 2 writes these module names into pickles; numpy 1.x wrote numpy.core; both are read
    from numpy._core import multiarray as _multiarray
    from numpy._core import numeric as _numeric
except ImportError:  # pragma: no cover (numpy 1.x)
    from numpy.core import multiarray as _multiarray
    from numpy.core import numeric as _numeric



def _latin1_bytes(text: str, encoding: str = "latin1") -> bytes:
    """``_codecs.encode`` as protocol 0-2 pickles use it for bytes, and no other codec (a codec lookup imports)."""
    if encoding not in ("latin1", "latin-1") or not isinstance(text, str):
        raise pickle.UnpicklingError(f"_codecs.encode with {encoding!r}: only latin1 text is read")
    return codecs.encode(text, "latin1")


_ALLOWED: dict[tuple[str, str], object] = {
    **{(f"numpy.{core}.multiarray", "_reconstruct"): _multiarray._reconstruct for core in ("core", "_core")},
    **{(f"numpy.{core}.multiarray", "scalar"): _multiarray.scalar for core in ("core", "_core")},
    **{(f"numpy.{core}.numeric", "_frombuffer"): _numeric._frombuffer for core in ("core", "_core")},  # protocol 5
    ("numpy", "ndarray"): np.ndarray,
    ("numpy", "dtype"): np.dtype,
    ("_codecs", "encode"): _latin1_bytes,  # an array's bytes in a protocol 0-2 pickle
    **{("builtins", t.__name__): t for t in (int, float, complex, bool, str, list, tuple, dict, set, frozenset)},
}
"""Every global a GMR pickle may name: numpy arrays, scalars and dtypes, and builtin value types. These
build values from values; none opens a file, imports a module or calls what it is given."""


class _Refused(pickle.UnpicklingError):
    def __init__(self, module: str, name: str):
        super().__init__(f"{module}.{name}")
        self.qualified = f"{module}.{name}"


class _ArraysOnly(pickle.Unpickler):
    """An unpickler that resolves only :data:`_ALLOWED`; any other global is refused before it is called."""

    def find_class(self, module: str, name: str) -> object:
        if module == "__builtin__":  # protocol 0-2 pickles name builtins so (Python 2's name)
            module = "builtins"
        try:
            return _ALLOWED[(module, name)]
        except KeyError:
            raise _Refused(module, name) from None


def is_gmr_file(path: str | Path) -> bool:
    """A pickle by its name (``.pkl``, ``.pickle``) or its first byte (protocol 2 and later start with 0x80)."""
    path = Path(path)
    if path.suffix.lower() in PICKLE_SUFFIXES:
        return True
    try:
        with open(path, "rb") as f:
            return f.read(1) == b"\x80"
    except OSError:
        return False


@dataclass(kw_only=True)
class GmrMotion:
    """A GMR file as read: the root, quaternion wxyz, and the joints; float64."""

    source: str
    fps: float
    root_pos: np.ndarray  # [T, 3]
    root_quat: np.ndarray  # [T, 4] wxyz, normalized
    joint_pos: np.ndarray  # [T, J] dof_pos
    local_body_pos: np.ndarray | None  # [T, B, 3]
    body_names: list[str] | None  # link_body_list
    quat_order: str
    """How ``root_rot`` was read (``xyzw``, GMR's order, unless the caller said ``wxyz``)."""
    other_keys: list[str] = field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return int(self.root_pos.shape[0])


def read_gmr(path: str | Path, quat_order: str = "xyzw") -> GmrMotion:
    """Read and validate a GMR pickle without running code; every problem is one line naming the file and key.

    ``quat_order`` says how ``root_rot`` is stored: ``xyzw`` (GMR's documented order) or ``wxyz`` (files of
    older GMR scripts, which saved MuJoCo's order unconverted). A root tilted more than 60 degrees on most
    frames, and upright when read the other way, gets a warning that names the option.
    """
    path = Path(path)
    source = str(path)
    if quat_order not in ("xyzw", "wxyz"):
        raise MotionFormatError(f"{source}: quat_order={quat_order!r}: expected 'xyzw' or 'wxyz'")
    if not path.is_file():
        raise MotionFormatError(f"{source}: motion file not found")
    data = path.read_bytes()
    if not data:
        raise MotionFormatError(f"{source}: not a readable GMR pickle (the file is empty)")
    try:
        payload = _ArraysOnly(io.BytesIO(data)).load()
    except _Refused as e:
        raise MotionFormatError(
            f"{source}: refused to unpickle {e.qualified}: a GMR file holds only numpy arrays, numbers, strings, "
            f"lists and dicts, and loading anything else could run code"
        ) from None
    except Exception as e:  # noqa: BLE001  (garbage bytes raise any of a dozen types from pickle and numpy)
        truncated = isinstance(e, EOFError) or "truncated" in str(e)
        why = "the data ends early: a truncated file" if truncated else f"{type(e).__name__}: {e}"
        raise MotionFormatError(f"{source}: not a readable GMR pickle ({why})") from None
    if not isinstance(payload, dict):
        raise MotionFormatError(f"{source}: expected a GMR dict ({LAYOUT}), found a pickled {type(payload).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in payload]
    if missing:
        raise MotionFormatError(f"{source}: missing key(s) {', '.join(missing)} (a GMR file holds {LAYOUT})")

    fps = _fps(payload["fps"], source)
    root_pos = _array(payload, "root_pos", source, (None, 3), "[T, 3]")
    frames = root_pos.shape[0]
    raw_rot = _array(payload, "root_rot", source, (frames, 4), "[T, 4]")
    joint_pos = _array(payload, "dof_pos", source, (frames, None), "[T, J]")
    norm = np.linalg.norm(raw_rot, axis=-1)
    off = np.abs(norm - 1.0) > QUAT_NORM_TOL
    if off.any():
        frame = int(np.argmax(off))
        raise MotionFormatError(f"{source}: key root_rot: expected unit quaternions (|q| within {QUAT_NORM_TOL:g} "
                                f"of 1), found |q| = {norm[frame]:.4g} at frame {frame}")
    raw_rot = raw_rot / norm[:, None]
    root_quat = xyzw_to_wxyz(raw_rot) if quat_order == "xyzw" else raw_rot

    local, names = payload.get("local_body_pos"), payload.get("link_body_list")
    if local is not None:
        local = _array(payload, "local_body_pos", source, (frames, None, 3), "[T, B, 3]")
    if names is not None:
        names = _names(names, source, None if local is None else local.shape[1])
    motion = GmrMotion(source=source, fps=fps, root_pos=root_pos, root_quat=root_quat, joint_pos=joint_pos,
                       local_body_pos=local, body_names=names, quat_order=quat_order,
                       other_keys=sorted(str(k) for k in payload if k not in REQUIRED_KEYS + OPTIONAL_KEYS))
    if note := _tilt_note(motion):
        warnings.warn(note, stacklevel=2)
    return motion


def _fps(value: object, source: str) -> float:
    a = np.asarray(value) if isinstance(value, (int, float, np.number, np.ndarray)) else None
    if a is None or isinstance(value, bool) or a.size != 1 or not np.issubdtype(a.dtype, np.number):
        raise MotionFormatError(f"{source}: key fps: expected a number > 0, found {_what(value)}")
    fps = float(a.reshape(()))
    if not (np.isfinite(fps) and fps > 0):
        raise MotionFormatError(f"{source}: key fps: expected a finite number > 0, found {fps}")
    return fps


def _array(payload: dict, key: str, source: str, shape: tuple[int | None, ...], want: str) -> np.ndarray:
    """``payload[key]`` as float64 of ``shape`` (None: any size >= 1), frames first; ``want`` names the shape."""
    value = payload[key]
    if shape[0] is not None:
        want += f" (T = {shape[0]}, the frames of root_pos)"
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionFormatError(f"{source}: key {key}: expected a numeric array {want}, found {_what(value)}") from None
    if a.ndim != len(shape) or any(s is not None and n != s for n, s in zip(a.shape, shape)) or a.shape[0] < 1:
        raise MotionFormatError(f"{source}: key {key}: expected shape {want}, found {list(a.shape)}")
    finite = np.isfinite(a.reshape(a.shape[0], -1)).all(axis=1)
    if not finite.all():
        raise MotionFormatError(f"{source}: key {key}: expected finite values, found a non-finite value at frame "
                                f"{int(np.argmax(~finite))}")
    return a


def _names(value: object, source: str, count: int | None) -> list[str]:
    items = value.tolist() if isinstance(value, np.ndarray) else value
    if not isinstance(items, (list, tuple)) or not all(isinstance(n, str) for n in items):
        raise MotionFormatError(f"{source}: key link_body_list: expected a list of body names, found {_what(value)}")
    if count is not None and len(items) != count:
        raise MotionFormatError(f"{source}: key link_body_list: expected {count} names (the bodies of "
                                f"local_body_pos), found {len(items)}")
    return list(items)


def _what(value: object) -> str:
    if isinstance(value, np.ndarray):
        return f"an array of shape {list(value.shape)} dtype {value.dtype}"
    text = repr(value)
    return f"{type(value).__name__} {text[:40] + '...' if len(text) > 40 else text}"


def _tilt_note(motion: GmrMotion) -> str:
    """A hint when the root reads as tilted on most frames but upright with the other quaternion order."""
    def tilted(q: np.ndarray) -> float:  # share of frames whose root z axis is more than 60 degrees from up
        return float(np.mean(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2) < TILT_LIMIT))

    other = "wxyz" if motion.quat_order == "xyzw" else "xyzw"
    reread = wxyz_to_xyzw(motion.root_quat) if other == "wxyz" else xyzw_to_wxyz(motion.root_quat)
    this_way, other_way = tilted(motion.root_quat), tilted(reread)
    if this_way <= 0.5 or other_way >= 0.5:
        return ""
    return (f"{motion.source}: root_rot read as {motion.quat_order} tilts the root more than 60 degrees from upright "
            f"on {this_way:.0%} of the frames, read as {other} on {other_way:.0%}; if the file stores {other} (older "
            f"GMR scripts saved MuJoCo's wxyz), pass --quat-order {other}")


# ---------------------------------------------------------------------- the check and the conversion
@dataclass(kw_only=True)
class GmrCheck:
    """The G1's forward kinematics from ``dof_pos`` (root at the origin) against ``local_body_pos``."""

    num_frames: int
    num_bodies: int
    body: str
    error: float  # [m], the worst over bodies and frames
    frame: int
    ignored: list[str]
    """Stored bodies the model lacks (not checked)."""

    @property
    def passed(self) -> bool:
        return self.error <= FK_POS_TOLERANCE

    def describe(self) -> str:
        verdict = "agrees" if self.passed else "disagrees"
        return (f"forward kinematics of the G1 from dof_pos on {self.num_frames} frames {verdict} with "
                f"local_body_pos of {self.num_bodies} bodies: worst {self.body} {self.error:.3g} m (frame "
                f"{self.frame}, tolerance {FK_POS_TOLERANCE} m)")

    def failure(self, source: str) -> str:
        return (f"{source}: forward kinematics of the G1 from dof_pos does not reproduce local_body_pos: body "
                f"{self.body!r} is {self.error:.3f} m from where the file has it (frame {self.frame}), tolerance "
                f"{FK_POS_TOLERANCE} m; dof_pos is not in the G1 joint order, or the file was retargeted to another "
                f"robot model (--no-check skips this check)")


def joint_count_error(motion: GmrMotion, joint_names: tuple[str, ...] | list[str]) -> str:
    """The refusal of a ``dof_pos`` that is not one column per joint of ``joint_names`` (empty when it is)."""
    if motion.joint_pos.shape[1] == len(joint_names):
        return ""
    return (f"{motion.source}: key dof_pos: expected {len(joint_names)} columns (the G1's joints, "
            f"{joint_names[0]} .. {joint_names[-1]}), found {motion.joint_pos.shape[1]}: a file retargeted to "
            f"another robot")


def check_local_body_pos(motion: GmrMotion, model, joint_names) -> GmrCheck | None:
    """Forward kinematics of ``model`` with the root at the origin, unrotated, and ``dof_pos`` placed by
    ``joint_names``, against the stored ``local_body_pos`` of every body the model has (None when the file
    stores no bodies or no names)."""
    import mujoco

    if motion.local_body_pos is None or motion.body_names is None:
        return None
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in motion.body_names]
    checked = [(i, b) for i, b in enumerate(ids) if b > 0]
    ignored = [n for n, b in zip(motion.body_names, ids) if b <= 0]
    if not checked:
        return GmrCheck(num_frames=motion.num_frames, num_bodies=0, body="", error=0.0, frame=0, ignored=ignored)
    free = [j for j in range(model.njnt) if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)][0]
    root_adr = int(model.jnt_qposadr[free])
    joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]
    if min(joint_ids) < 0:
        raise MotionFormatError(f"{motion.source}: the model has no joint {joint_names[joint_ids.index(-1)]!r}")
    joint_adr = [int(model.jnt_qposadr[j]) for j in joint_ids]
    qpos = np.tile(model.qpos0, (motion.num_frames, 1))
    qpos[:, root_adr:root_adr + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    qpos[:, joint_adr] = motion.joint_pos
    file_ids, model_ids = [i for i, _ in checked], [b for _, b in checked]
    xpos, _ = clip_forward_kinematics(model, qpos, model_ids)
    err = np.linalg.norm(xpos - motion.local_body_pos[:, file_ids], axis=-1)  # [T, B]
    frame, body = np.unravel_index(int(np.argmax(err)), err.shape)
    return GmrCheck(num_frames=motion.num_frames, num_bodies=len(checked), body=motion.body_names[file_ids[body]],
                    error=float(err[frame, body]), frame=int(frame), ignored=ignored)


def convert_gmr(in_path: str | Path, out_path: str | Path, output_fps: float = 50.0, input_fps: float | None = None,
                quat_order: str = "xyzw", check: bool = True, model=None, progress: bool = False):
    """GMR pickle -> motion NPZ: read, check, resample to ``output_fps``, forward kinematics, save. Returns the clip.

    ``input_fps``, when given, must be the file's ``fps``; ``model`` defaults to the project's G1.
    """
    motion = read_gmr(in_path, quat_order)
    if input_fps is not None and abs(input_fps - motion.fps) > 1e-9 * motion.fps:
        raise MotionFormatError(f"{in_path}: --input-fps {input_fps:g} contradicts the file's fps {motion.fps:g} "
                                f"(a GMR file states its rate: leave --input-fps out)")
    # imported once the file is read: a bad file is refused before torch and the model load
    from locomimic.motions.convert import save_g1_qpos_clip
    from locomimic.robots.unitree_g1 import JOINT_NAMES, g1_model

    if error := joint_count_error(motion, JOINT_NAMES):
        raise MotionFormatError(error)
    model = model if model is not None else g1_model(with_actuators=False)
    if check and (result := check_local_body_pos(motion, model, JOINT_NAMES)) is not None and not result.passed:
        raise MotionFormatError(result.failure(motion.source))
    return save_g1_qpos_clip(model, motion.root_pos, motion.root_quat, motion.joint_pos, motion.fps, output_fps,
                             in_path, out_path, progress)


def describe_gmr(path: str | Path, quat_order: str = "xyzw", check: bool = True) -> tuple[list[str], str]:
    """``locomimic-motion info``'s lines for a GMR file, and the refusal to raise after them (empty: none)."""
    from locomimic.robots.unitree_g1 import JOINT_NAMES, g1_model

    m = read_gmr(path, quat_order)
    shape = lambda a: "[" + ", ".join(map(str, a.shape)) + "]"  # noqa: E731
    stored = f"local_body_pos {shape(m.local_body_pos)}" if m.local_body_pos is not None else "local_body_pos None"
    lines = [
        f"file:     {path}",
        f"format:   GMR pickle: root_pos {shape(m.root_pos)}, root_rot {shape(m.root_quat)}, dof_pos "
        f"{shape(m.joint_pos)}, {stored}; the converter recomputes the bodies by forward kinematics",
        f"fps:      {m.fps:g}",
        f"frames:   {m.num_frames}",
        f"duration: {(m.num_frames - 1) / m.fps:.3f} s",
        f"quats:    root_rot read as {m.quat_order} ({GMR_ORDER if m.quat_order == 'xyzw' else 'as asked'})",
    ]
    if m.other_keys:
        lines.append(f"other:    {len(m.other_keys)} other key(s), ignored: {', '.join(m.other_keys)}")
    failure = joint_count_error(m, JOINT_NAMES)
    if failure:
        lines.append(f"joints ({m.joint_pos.shape[1]}): dof_pos columns, not the G1's {len(JOINT_NAMES)}")
    else:
        lines.append(f"joints ({len(JOINT_NAMES)}): dof_pos columns in the G1 joint order: {', '.join(JOINT_NAMES)}")
    names = ", ".join(m.body_names) if m.body_names is not None else "(no link_body_list stored)"
    lines.append(f"bodies ({len(m.body_names) if m.body_names is not None else 0}): {names}")
    result = None if failure or not check else check_local_body_pos(m, g1_model(with_actuators=False), JOINT_NAMES)
    if result is not None and result.ignored:
        lines.append(f"ignored:  {len(result.ignored)} bodies not in the G1: {', '.join(result.ignored)}")
    if result is not None:
        lines.append(f"check:    {result.describe()}")
        failure = "" if result.passed else result.failure(m.source)
    else:
        why = ("turned off" if not check else f"dof_pos is not the G1's {len(JOINT_NAMES)} joints" if failure
               else "the file stores no local_body_pos / link_body_list")
        lines.append(f"check:    skipped: {why}")
    lines.append(f"convert:  locomimic-motion convert {path} -o {Path(path).with_suffix('.npz')}")
    return lines, failure
