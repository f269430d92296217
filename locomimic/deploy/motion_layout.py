"""Motion NPZ files written by other tools: their layout, their quaternion order, and a kinematic check.

Three layouts load (:attr:`MotionLayout.name`):

- ``named``: ours, and BeyondMimic-style files with ``joint_names`` / ``body_names``.
- ``unnamed``: no name arrays, e.g. mjlab's converter output (``joint_pos [T, 29]``, bodies ``[T, 30, ...]``).
  Where a count equals the robot model's, the model's order is assumed (one notice says so) and checked.
- ``qpos``: ``joint_pos`` holds the whole ``qpos`` (root position 3, root quaternion 4, the joints:
  ``[T, 36]`` for the G1) and ``joint_vel`` the ``qvel`` (``[T, 35]``); the root columns are dropped
  (the root is the root body's pose in the body arrays; a file without the root body gets it from
  them), the joints are kept.

Body names the model lacks (hands, head, sensor frames) stay in the clip until a caller selects the
bodies it tracks by name. Quaternions are ``wxyz`` unless the file's ``quat_order`` field or the
caller's ``quat_order`` says ``xyzw``; with ``auto`` and no field, forward kinematics decides.

The check: on every frame, MuJoCo's forward kinematics of the robot (CPU, ``mj_kinematics``) from the
stored root pose and joint angles must put every stored body of the model where the file has it. The
caller names the robot: training the G1 or MyoFullBody by the file's joint names
(:mod:`locomimic.motions.layout`), deployment the policy's own MJCF. A file whose ``joint_names`` were
permuted without their columns, or whose assumed order is wrong, fails here naming the worst body, its
error and its frame instead of training on (or deploying with) an impossible reference.

Like :mod:`.motion_file` this is core code without torch, so deployment reads a clip exactly as training does.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple, Sequence

import mujoco
import numpy as np

from locomimic.deploy.frames import quat_apply, quat_error_magnitude, xyzw_to_wxyz
from locomimic.deploy.kinematics import clip_forward_kinematics
from locomimic.deploy.motion_file import QUAT_NORM_TOL, MotionFormatError, read_arrays, select_arrays, validate_arrays

QUAT_ORDERS = ("auto", "wxyz", "xyzw")
FK_POS_TOLERANCE = 0.02
"""Largest body position error [m] of the check: millimetres of model difference pass, a permuted joint
moves bodies by decimetres."""
FK_ROT_TOLERANCE = 0.1
"""Largest body orientation error [rad] of the check."""


def model_names(model: mujoco.MjModel) -> tuple[list[str], list[str], str]:
    """(1-dof joint names in qpos order, body names without the world, the free root's body name)."""
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    joints = [model.joint(j).name for j in range(model.njnt) if int(model.jnt_type[j]) in one_dof]
    bodies = [model.body(b).name for b in range(1, model.nbody)]
    free = [j for j in range(model.njnt) if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
    return joints, bodies, model.body(int(model.jnt_bodyid[free[0]])).name


@dataclass(kw_only=True)
class KinematicCheck:
    """Forward kinematics against the stored bodies on every frame; errors are the worst over the clip."""

    num_frames: int
    num_bodies: int
    model: str
    """The robot whose forward kinematics ran (``G1``, ``MyoFullBody``, the policy's robot ...)."""
    pos_body: str
    pos_error: float  # [m]
    pos_frame: int
    rot_body: str
    rot_error: float  # [rad]
    rot_frame: int

    @property
    def passed(self) -> bool:
        return self.pos_error <= FK_POS_TOLERANCE and self.rot_error <= FK_ROT_TOLERANCE

    def summary(self) -> str:
        verdict = "agrees" if self.passed else "disagrees"
        return (f"forward kinematics {verdict} on {self.num_frames} frames (worst {self.pos_error:.2g} m, "
                f"{self.rot_error:.2g} rad)")

    def describe(self) -> str:
        verdict = "agrees" if self.passed else "disagrees"
        return (f"forward kinematics of the {self.model} on {self.num_frames} frames {verdict} with {self.num_bodies} "
                f"stored bodies: worst position {self.pos_body} {self.pos_error:.3g} m, worst orientation "
                f"{self.rot_body} {self.rot_error:.3g} rad (tolerance {FK_POS_TOLERANCE} m, {FK_ROT_TOLERANCE} rad)")


@dataclass(kw_only=True)
class MotionLayout:
    """How a file was read: what :func:`read_layout` detected and checked."""

    name: str
    """``named``, ``unnamed`` or ``qpos`` (see the module docstring)."""
    model: str
    """The robot the file's names and counts were read against."""
    num_joints: int
    num_bodies: int
    assumed: list[str] = field(default_factory=list)
    """The name arrays (``joint_names``, ``body_names``) taken from the model's order, not the file."""
    assumed_order: str = ""
    """The model order assumed for them (``29 joints a .. b, 30 bodies c .. d``)."""
    quat_order: str = "wxyz"
    """The file's quaternion order (the clip holds wxyz)."""
    quat_order_from: str = "the format's default"
    ignored_bodies: list[str] = field(default_factory=list)
    """Stored bodies the model lacks: kept in the clip, not checked."""
    root_from_qpos: str = ""
    """The root body added from a qpos layout's root columns, when the body arrays lack it."""
    check: KinematicCheck | None = None
    check_skipped: str = ""
    """Why no check ran (empty when one did)."""

    def describe(self) -> list[str]:
        """``key: value`` lines for ``locomimic-motion info``."""
        what = {
            "named": "joint and body arrays with their names",
            "unnamed": "joint and body arrays without names",
            "qpos": (f"joint_pos holds the qpos (root position 3, root quaternion 4, {self.num_joints} joints), "
                     f"joint_vel the qvel (root 6, {self.num_joints} joints)"),
        }[self.name]
        lines = [f"layout:   {self.name}: {what}"]
        if self.assumed:
            lines.append(f"names:    {', '.join(self.assumed)} not stored: assumed in the {self.model} model order")
        lines.append(f"quats:    {self.quat_order} ({self.quat_order_from})")
        if self.root_from_qpos:
            lines.append(f"root:     {self.root_from_qpos!r} not among the bodies: its arrays are the qpos root's")
        if self.ignored_bodies:
            lines.append(f"ignored:  {len(self.ignored_bodies)} bodies not in the {self.model}: "
                         f"{', '.join(self.ignored_bodies)}")
        lines.append(f"check:    {self.check.describe() if self.check else 'skipped: ' + self.check_skipped}")
        return lines


class MotionFile(NamedTuple):
    """A motion file as :func:`read_motion_file` read it: the selected arrays (float32, quaternions wxyz)."""

    fps: float
    joint_names: list[str]
    body_names: list[str]
    arrays: dict[str, np.ndarray]
    """The :data:`~.motion_file.ARRAY_FIELDS`, joints and bodies as requested."""
    layout: MotionLayout


def read_motion_file(path: str | Path, robot_for: Callable[[dict[str, np.ndarray]], tuple[mujoco.MjModel, str]],
                     joint_names: Sequence[str] | None = None, body_names: Sequence[str] | None = None,
                     quat_order: str = "auto", check: bool = True) -> MotionFile:
    """The one reading of a motion NPZ, for training and deployment alike: read, validate, check, select.

    ``robot_for(arrays)`` gives the model whose forward kinematics checks the file and its name for messages
    (training picks it by the file's joint names, deployment returns the policy's robot); the requested
    joints and bodies are kept in the requested order (see :func:`.motion_file.select_arrays`).
    """
    source = str(path)
    arrays = read_arrays(path)
    arrays, layout = read_layout(arrays, source, *robot_for(arrays), quat_order, check)
    enforce(layout, source)
    selected, joints, bodies = select_arrays(arrays, source, joint_names, body_names)
    return MotionFile(float(np.asarray(arrays["fps"]).reshape(())), joints, bodies, selected, layout)


def read_layout(arrays: dict[str, np.ndarray], source: str, model: mujoco.MjModel, model_name: str,
                quat_order: str = "auto", check: bool = True) -> tuple[dict[str, np.ndarray], MotionLayout]:
    """The file's arrays in the clip layout (joints only, wxyz, names where assumed) and how it was read.

    The arrays are validated; a failed check is recorded in the layout, not raised (see :func:`enforce`).
    """
    if quat_order not in QUAT_ORDERS:
        raise MotionFormatError(f"{source}: quat_order={quat_order!r}: expected one of {', '.join(QUAT_ORDERS)}")
    arrays = dict(arrays)
    model_joints, model_bodies, root_name = model_names(model)
    order, order_from = _stated_quat_order(arrays, source, quat_order)
    name = "named" if "joint_names" in arrays or "body_names" in arrays else "unnamed"
    root = None
    if _is_qpos_layout(arrays, len(model_joints)):
        name = "qpos"
        root = _split_qpos(arrays, source)
    assumed = _assume_names(arrays, model_joints, model_bodies)
    validate_arrays(arrays, source)

    joints = arrays["joint_names"].tolist() if "joint_names" in arrays else None
    bodies = arrays["body_names"].tolist() if "body_names" in arrays else None
    assumed_order = [f"{len(model_joints)} joints {model_joints[0]} .. {model_joints[-1]}"] \
        if "joint_names" in assumed else []
    assumed_order += [f"{len(model_bodies)} bodies {model_bodies[0]} .. {model_bodies[-1]}"] \
        if "body_names" in assumed else []
    layout = MotionLayout(name=name, model=model_name, num_joints=arrays["joint_pos"].shape[1],
                          num_bodies=arrays["body_pos_w"].shape[1], assumed=assumed,
                          assumed_order=", ".join(assumed_order), quat_order=order or "wxyz",
                          quat_order_from=order_from, ignored_bodies=[b for b in bodies or [] if b not in model_bodies])
    if not check:
        layout.check_skipped = "turned off"
    elif joints is None or bodies is None:
        layout.check_skipped = f"the file has no names and its counts are not the {model_name}'s"
    elif missing := [j for j in model_joints if j not in joints]:
        layout.check_skipped = f"the file lacks {len(missing)} {model_name} joint(s) ({', '.join(missing[:3])}...)"
    elif root is None and root_name not in bodies:
        layout.check_skipped = f"the file has neither a qpos root nor the root body {root_name!r}"
    else:
        _run_check(layout, model, arrays, root, order, root_name)

    if layout.quat_order == "xyzw":  # converted once, here
        arrays["body_quat_w"] = xyzw_to_wxyz(arrays["body_quat_w"])
        if root is not None:
            root[0][:, 3:] = xyzw_to_wxyz(root[0][:, 3:])
    if root is not None and bodies is not None and root_name not in bodies:
        _add_root_body(arrays, root_name, *root)
        layout.num_bodies += 1
        layout.root_from_qpos = root_name
    return arrays, layout


def _run_check(layout: MotionLayout, model: mujoco.MjModel, arrays: dict[str, np.ndarray],
               root: tuple[np.ndarray, np.ndarray] | None, order: str | None, root_name: str) -> None:
    """The check in the stated quaternion order, or in both when none is stated (the passing one is taken)."""
    results = []
    for o in [order] if order else ["wxyz", "xyzw"]:  # xyzw only tried when wxyz fails
        results.append((o, _check(model, layout.model, arrays, None if root is None else root[0], o, root_name)))
        if results[-1][1].passed:
            break
    passing = [r for r in results if r[1].passed]
    best = passing[0] if passing else min(results, key=lambda r: r[1].pos_error)
    layout.check = best[1]
    if order is None:
        layout.quat_order = best[0]
        if not passing:
            layout.quat_order_from = "the closer fit of wxyz and xyzw; neither passes the check"
        elif best[0] == "wxyz":
            layout.quat_order_from = "the format's order, confirmed by forward kinematics"
        else:
            layout.quat_order_from = "detected by forward kinematics"


def enforce(layout: MotionLayout, source: str, notify: bool = True) -> None:
    """Raise for a failed check; with ``notify``, warn once of what was assumed (names, quaternion order)."""
    c = layout.check
    if c is not None and not c.passed:
        if c.pos_error > FK_POS_TOLERANCE:
            worst = f"body {c.pos_body!r} is {c.pos_error:.3f} m from where the file has it (frame {c.pos_frame})"
        else:
            worst = f"body {c.rot_body!r} is turned {c.rot_error:.3f} rad from the file's (frame {c.rot_frame})"
        if layout.assumed:
            why = (f"the file stores no {' / '.join(layout.assumed)} and is not in the {layout.model} model order "
                   f"assumed: store the names")
        else:
            why = ("joint_names do not match the joint_pos columns, or the file was made for another robot model "
                   "(check_kinematics=false skips this check)")
        raise MotionFormatError(
            f"{source}: forward kinematics of the stored root and joints does not reproduce the stored bodies: "
            f"{worst}, tolerance {FK_POS_TOLERANCE} m / {FK_ROT_TOLERANCE} rad; {why}"
        )
    notes = []
    if layout.assumed:
        notes.append(f"no {' / '.join(layout.assumed)} stored; assuming the {layout.model} model order "
                     f"({layout.assumed_order})")
    if layout.quat_order_from == "detected by forward kinematics" and layout.quat_order != "wxyz":
        notes.append(f"quaternions read as {layout.quat_order} (detected by forward kinematics)")
    if notes and notify:
        checked = layout.check.summary() if layout.check else f"not checked ({layout.check_skipped})"
        warnings.warn(f"{source}: {'; '.join(notes)}; {checked}", stacklevel=3)


def _split_qpos(arrays: dict[str, np.ndarray], source: str) -> tuple[np.ndarray, np.ndarray]:
    """Drop the root columns of a qpos layout's joint arrays; returns ``(root qpos [T, 7], root qvel [T, 6])``."""
    jp, jv = arrays["joint_pos"], arrays["joint_vel"]
    root_qpos = np.array(jp[:, :7], dtype=np.float64)  # position, quaternion (in the file's order)
    root_qvel = np.array(jv[:, :6], dtype=np.float64)  # linear (world frame), angular (root frame, MuJoCo's)
    arrays["joint_pos"], arrays["joint_vel"] = jp[:, 7:], jv[:, 6:]
    norm = np.linalg.norm(root_qpos[:, 3:], axis=-1)
    bad = ~np.isfinite(norm) | (np.abs(norm - 1.0) > QUAT_NORM_TOL)
    if bad.any():
        frame = int(np.argmax(bad))
        raise MotionFormatError(
            f"{source}: field joint_pos (qpos layout): expected a unit root quaternion in columns 3-6 "
            f"(|q| within {QUAT_NORM_TOL} of 1), found |q| = {norm[frame]:.4g} at frame {frame}"
        )
    return root_qpos, root_qvel


def _assume_names(arrays: dict[str, np.ndarray], model_joints: list[str], model_bodies: list[str]) -> list[str]:
    """Name the axes a file left unnamed with the model's order where the counts are the model's."""
    assumed = []
    for key, data, names, ndim in (("joint_names", "joint_pos", model_joints, 2),
                                   ("body_names", "body_pos_w", model_bodies, 3)):
        a = arrays.get(data)
        if key not in arrays and getattr(a, "ndim", 0) == ndim and a.shape[1] == len(names):
            arrays[key] = np.asarray(names)
            assumed.append(key)
    return assumed


def _add_root_body(arrays: dict[str, np.ndarray], root_name: str, root_qpos: np.ndarray,
                   root_qvel: np.ndarray) -> None:
    """Prepend the root body, from a qpos layout's root columns (quaternion wxyz), to a file without it."""
    quat = root_qpos[:, 3:] / np.linalg.norm(root_qpos[:, 3:], axis=-1, keepdims=True)
    ang_vel_w = quat_apply(quat, root_qvel[:, 3:])
    root = {"body_pos_w": root_qpos[:, :3], "body_quat_w": quat, "body_lin_vel_w": root_qvel[:, :3],
            "body_ang_vel_w": ang_vel_w}
    for key, value in root.items():
        arrays[key] = np.concatenate([value[:, None].astype(arrays[key].dtype), arrays[key]], axis=1)
    arrays["body_names"] = np.concatenate([[root_name], arrays["body_names"]])


def _stated_quat_order(arrays: dict[str, np.ndarray], source: str, option: str) -> tuple[str | None, str]:
    """(order or None for detection, where it comes from); the file's ``quat_order`` field is removed."""
    stated = arrays.pop("quat_order", None)
    if stated is not None:
        stated = str(np.asarray(stated).reshape(-1)[0]) if np.asarray(stated).size == 1 else repr(stated.tolist())
        if stated not in ("wxyz", "xyzw"):
            raise MotionFormatError(f"{source}: field quat_order: expected 'wxyz' or 'xyzw', found {stated!r}")
        if option != "auto" and option != stated:
            raise MotionFormatError(f"{source}: quat_order={option!r}, but the file's quat_order field says {stated!r}")
        return stated, "the file's quat_order field"
    if option != "auto":
        return option, f"quat_order={option}"
    return None, "the format's default"


def _is_qpos_layout(arrays: dict[str, np.ndarray], model_num_joints: int) -> bool:
    """``joint_pos [T, 7 + J]`` and ``joint_vel [T, 6 + J]``, J the stored names' count (else the model's)."""
    jp, jv = arrays.get("joint_pos"), arrays.get("joint_vel")
    if getattr(jp, "ndim", 0) != 2 or getattr(jv, "ndim", 0) != 2 or jp.shape[0] != jv.shape[0]:
        return False
    names = arrays.get("joint_names")
    J = len(names) if names is not None and np.asarray(names).ndim == 1 else model_num_joints
    return jp.shape[1] == J + 7 and jv.shape[1] == J + 6


def _check(model: mujoco.MjModel, model_name: str, arrays: dict[str, np.ndarray], root_qpos: np.ndarray | None,
           order: str, root_name: str) -> KinematicCheck:
    """Forward kinematics of every frame with the file's quaternions read as ``order``.

    Every frame, not a sample: a wrong stretch of a few seconds (two joints swapped while a dancer turns)
    is as impossible a reference as a wrong file. One ``mj_kinematics`` a frame, about 0.1 s a minute of a
    50 fps G1 clip (docs/reliability.md).
    """
    T = arrays["joint_pos"].shape[0]
    joints = arrays["joint_names"].tolist()
    bodies = arrays["body_names"].tolist()
    wxyz = np.asarray if order == "wxyz" else xyzw_to_wxyz
    free = [j for j in range(model.njnt) if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)][0]
    root_adr = int(model.jnt_qposadr[free])
    columns, adrs = [], []
    for i, n in enumerate(joints):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
        if j >= 0 and int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE):
            columns.append(i)
            adrs.append(int(model.jnt_qposadr[j]))
    checked = [(i, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)) for i, n in enumerate(bodies)]
    checked = [(i, b) for i, b in checked if b > 0]
    file_ids = np.asarray([i for i, _ in checked])
    model_ids = np.asarray([b for _, b in checked])

    qpos = np.tile(model.qpos0, (T, 1))  # [T, nq]
    if root_qpos is not None:
        qpos[:, root_adr:root_adr + 3] = root_qpos[:, :3]
        qpos[:, root_adr + 3:root_adr + 7] = wxyz(root_qpos[:, 3:])
    else:
        r = bodies.index(root_name)
        qpos[:, root_adr:root_adr + 3] = arrays["body_pos_w"][:, r]
        qpos[:, root_adr + 3:root_adr + 7] = wxyz(np.asarray(arrays["body_quat_w"][:, r], dtype=np.float64))
    qpos[:, adrs] = arrays["joint_pos"][:, columns]
    xpos, xquat = clip_forward_kinematics(model, qpos, model_ids)  # [T, B, 3], [T, B, 4]
    stored_pos = np.asarray(arrays["body_pos_w"][:, file_ids], dtype=np.float64)
    stored_quat = wxyz(np.asarray(arrays["body_quat_w"][:, file_ids], dtype=np.float64))
    pos_err = np.linalg.norm(xpos - stored_pos, axis=-1)  # [T, B]
    rot_err = quat_error_magnitude(xquat, stored_quat)  # [T, B]
    pf, pb = np.unravel_index(int(np.argmax(pos_err)), pos_err.shape)
    rf, rb = np.unravel_index(int(np.argmax(rot_err)), rot_err.shape)
    return KinematicCheck(
        num_frames=T, num_bodies=len(checked), model=model_name,
        pos_body=bodies[file_ids[pb]], pos_error=float(pos_err[pf, pb]), pos_frame=int(pf),
        rot_body=bodies[file_ids[rb]], rot_error=float(rot_err[rf, rb]), rot_frame=int(rf),
    )
