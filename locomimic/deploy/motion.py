"""The motion reference of a tracking policy, stepped at the control rate from frame 0 of one clip.

Two sources: a motion NPZ (the tracking task's format: ``fps, joint_pos, joint_vel, body_pos_w,
body_quat_w, body_lin_vel_w, body_ang_vel_w`` plus ``joint_names`` / ``body_names``), read and checked by
the functions training reads it with (:mod:`.motion_layout`, numpy and mujoco), or the clip baked into a policy exported by :func:`locomimic.tasks.tracking.export.export_policy_with_motion`
(inputs ``obs, time_step``; outputs ``actions`` then the reference at frame ``time_step``).

The clock is the env's: step ``k`` is ``k x step_dt x fps`` frames, held as an exact fraction, and a
point between two stored frames is interpolated (lerp, slerp for orientations), as
:meth:`locomimic.motions.MotionLibrary.state_at_frame` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import mujoco
import numpy as np

from locomimic.deploy.frames import slerp
from locomimic.deploy.metadata import MetadataError, PolicyMetadata
from locomimic.deploy.motion_file import MotionFormatError, split_clip_name
from locomimic.deploy.motion_layout import read_motion_file

MOTION_OUTPUTS = ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")
"""Reference arrays of a clip frame, in the baked-in policy's output order."""


@dataclass
class MotionFrame:
    """The reference at one instant; joints in the robot's model order (the env entity's, which the motion
    command uses), bodies in ``body_names`` order, world frame."""

    body_names: list[str]
    joint_pos: np.ndarray  # [J]
    joint_vel: np.ndarray  # [J]
    body_pos_w: np.ndarray  # [B, 3]
    body_quat_w: np.ndarray  # [B, 4] wxyz
    body_lin_vel_w: np.ndarray  # [B, 3]
    body_ang_vel_w: np.ndarray  # [B, 3]

    def index(self, name: str) -> int:
        return self.body_names.index(name)

    def lerp(self, other: MotionFrame, alpha: float) -> MotionFrame:
        if alpha == 0.0:
            return self
        mix = lambda a, b: a + alpha * (b - a)  # noqa: E731
        return MotionFrame(
            self.body_names, mix(self.joint_pos, other.joint_pos), mix(self.joint_vel, other.joint_vel),
            mix(self.body_pos_w, other.body_pos_w), slerp(self.body_quat_w, other.body_quat_w, alpha),
            mix(self.body_lin_vel_w, other.body_lin_vel_w), mix(self.body_ang_vel_w, other.body_ang_vel_w),
        )  # fmt: skip


class MotionReference:
    """A clip of ``num_frames`` frames at ``fps``, read at env step ``k`` by :meth:`at_step`."""

    def __init__(self, fps: float, num_frames: int, step_dt: float, source: str):
        self.fps, self.num_frames, self.source = float(fps), int(num_frames), source
        self._per_step = Fraction(step_dt * self.fps).limit_denominator(10**6)  # frames per env step
        self.num_steps = math.floor((self.num_frames - 1) / self._per_step)
        """The last env step the clip covers (the clip's duration in steps)."""

    def _position(self, k: int) -> Fraction:
        return min(k * self._per_step, Fraction(self.num_frames - 1))

    def frame_of(self, k: int) -> int:
        """The stored frame at or just before env step ``k``."""
        return math.floor(self._position(k))

    def at_step(self, k: int) -> MotionFrame:
        position = self._position(k)
        i0 = math.floor(position)
        alpha = float(position - i0)
        first, second = self._frames(i0, min(i0 + 1, self.num_frames - 1))
        return first.lerp(second, alpha)

    def _frames(self, i0: int, i1: int) -> tuple[MotionFrame, MotionFrame]:
        raise NotImplementedError


class ClipReference(MotionReference):
    """A motion NPZ read exactly as training reads it (:func:`.motion_layout.read_motion_file`: the same
    validation and forward-kinematics check, here of the policy's robot ``model``), its joints reordered as
    ``joint_names`` and its bodies as ``body_names``. ``model_name`` names the robot in messages.

    ``path`` may name a dataset clip with its frame range, ``walk.npz[100:400]`` (frames 100 .. 399; see
    :mod:`locomimic.motions.dataset`), as the policy's ``motion_clips`` metadata lists them."""

    def __init__(self, path: str | Path, joint_names: list[str], body_names: list[str], model: mujoco.MjModel,
                 step_dt: float, model_name: str = "policy's robot"):  # fmt: skip
        file, frames = (path, None) if Path(path).exists() else split_clip_name(str(path))
        clip = read_motion_file(file, lambda arrays: (model, model_name), joint_names, body_names)
        count = clip.arrays["joint_pos"].shape[0]
        start, end = frames or (0, count)
        if end > count:
            raise MotionFormatError(f"{path}: frames [{start}, {end}] are outside the clip's {count} frames "
                                    f"(expected 0 <= start < end <= {count})")  # fmt: skip
        self._arrays = {k: clip.arrays[k][start:end].astype(np.float64) for k in MOTION_OUTPUTS}
        self.body_names = list(body_names)
        super().__init__(clip.fps, end - start, step_dt, str(path))

    def _frames(self, i0: int, i1: int) -> tuple[MotionFrame, MotionFrame]:
        a = self._arrays
        return tuple(MotionFrame(self.body_names, *(a[k][i] for k in MOTION_OUTPUTS)) for i in (i0, i1))


def is_training_clip(motion: str | Path, clips: list[str]) -> bool:
    """Whether ``motion`` (a file, or ``file[start:end]``) is one of the dataset ``clips`` a policy was
    trained on (its ``motion_clips`` metadata: names below the dataset's folder, so compared as path tails)."""
    file, frames = split_clip_name(str(motion)) if not Path(motion).exists() else (str(motion), None)
    path = Path(file).as_posix()
    for name in clips:
        trained, trained_frames = split_clip_name(name)
        if trained_frames == frames and (path == trained or path.endswith("/" + trained)):
            return True
    return False


class BakedReference(MotionReference):
    """The clip inside a policy file, read by running it with a zero observation at ``time_step``."""

    def __init__(self, session, meta: PolicyMetadata, obs_dim: int):
        outputs = [o.name for o in session.get_outputs()]
        lacking = [n for n in MOTION_OUTPUTS if n not in outputs]
        if lacking:
            raise MetadataError(f"{meta.path}: the policy has no baked-in motion (outputs {outputs} lack {lacking}); "
                                f"pass --motion CLIP")  # fmt: skip
        self._session, self._obs = session, np.zeros((2, obs_dim), dtype=np.float32)
        self.body_names = meta.strings("body_names", "the reference bodies")
        fps = meta.number("motion_fps", "the baked-in clip's frame rate")
        frames = int(meta.number("motion_num_frames", "the baked-in clip's length"))
        super().__init__(fps, frames, meta.step_dt, f"{meta.path.name} (baked in)")

    def _frames(self, i0: int, i1: int) -> tuple[MotionFrame, MotionFrame]:
        steps = np.array([[i0], [i1]], dtype=np.float32)
        out = self._session.run(list(MOTION_OUTPUTS), {"obs": self._obs, "time_step": steps})
        return tuple(MotionFrame(self.body_names, *(x[k].astype(np.float64) for x in out)) for k in (0, 1))
