"""All motion clips on the device, concatenated, with batched lookup for the motion command.

Clips of different lengths and frame rates live in one set of ``[total_frames, ...]`` tensors;
``clip_ids`` index clips, ``times`` are seconds from a clip's first frame. Lookups are pure tensor
ops (no Python loop over envs, no host sync), so they run inside a captured step.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple, Sequence

import mujoco
import torch

from locomimic.motions.formats import MotionClip, MotionFormatError, load_npz
from locomimic.utils.math import slerp


class MotionState(NamedTuple):
    """The reference at one instant for each of ``N`` queries; world frame, quaternions wxyz."""

    joint_pos: torch.Tensor  # [N, J]
    joint_vel: torch.Tensor  # [N, J]
    body_pos_w: torch.Tensor  # [N, B, 3]
    body_quat_w: torch.Tensor  # [N, B, 4]
    body_lin_vel_w: torch.Tensor  # [N, B, 3]
    body_ang_vel_w: torch.Tensor  # [N, B, 3]


class MotionLibrary:
    """Clips (or NPZ paths) held as device tensors.

    ``joint_names`` / ``body_names`` select and order the joints and bodies of every clip (default:
    the first clip's); each clip is remapped by name, so files with other orders mix freely.
    ``weights`` (one per clip, default uniform) drive :meth:`sample_clips`. ``quat_order``,
    ``check_kinematics`` and ``robot`` (the robot being trained) go to :func:`load_npz` for the paths.
    """

    def __init__(self, clips: Sequence[MotionClip | str | Path], device: str | torch.device = "cpu",
                 joint_names: Sequence[str] | None = None, body_names: Sequence[str] | None = None,
                 weights: Sequence[float] | None = None, quat_order: str = "auto", check_kinematics: bool = True,
                 robot: Callable[[], tuple[mujoco.MjModel, str]] | None = None):
        if isinstance(clips, (str, Path, MotionClip)):
            clips = [clips]
        if len(clips) == 0:
            raise MotionFormatError("MotionLibrary: expected at least one clip, found none")
        loaded: list[MotionClip] = []
        for i, c in enumerate(clips):
            if isinstance(c, MotionClip):
                loaded.append(c.select(joint_names, body_names, source=f"clip {i}"))
            else:
                loaded.append(load_npz(c, joint_names, body_names, quat_order, check_kinematics, robot))
            if joint_names is None and loaded[0].joint_names:
                joint_names = loaded[0].joint_names
            if body_names is None and loaded[0].body_names:
                body_names = loaded[0].body_names
        first = loaded[0]
        for i, c in enumerate(loaded[1:], start=1):
            if c.joint_pos.shape[1] != first.joint_pos.shape[1] or c.body_pos_w.shape[1] != first.body_pos_w.shape[1]:
                raise MotionFormatError(
                    f"MotionLibrary: clip {i} has {c.joint_pos.shape[1]} joints and {c.body_pos_w.shape[1]} bodies, "
                    f"expected {first.joint_pos.shape[1]} and {first.body_pos_w.shape[1]} like clip 0"
                )
        self.device = torch.device(device)
        self.joint_names: list[str] = list(first.joint_names)
        self.body_names: list[str] = list(first.body_names)
        self.num_clips = len(loaded)

        def cat(field: str) -> torch.Tensor:
            return torch.cat([torch.as_tensor(getattr(c, field)) for c in loaded]).to(self.device)

        self.joint_pos = cat("joint_pos")  # [total_frames, J]
        self.joint_vel = cat("joint_vel")
        self.body_pos_w = cat("body_pos_w")  # [total_frames, B, 3]
        self.body_quat_w = cat("body_quat_w")  # [total_frames, B, 4]
        self.body_lin_vel_w = cat("body_lin_vel_w")
        self.body_ang_vel_w = cat("body_ang_vel_w")

        num_frames = torch.tensor([c.num_frames for c in loaded], dtype=torch.long)
        self.num_frames = num_frames.to(self.device)  # [C]
        self.frame_offsets = (torch.cumsum(num_frames, 0) - num_frames).to(self.device)  # [C]
        self.fps = torch.tensor([c.fps for c in loaded], dtype=torch.float32, device=self.device)  # [C]
        self.durations = (self.num_frames - 1).float() / self.fps  # [C] seconds, first to last frame

        if weights is None:
            self.weights = torch.ones(self.num_clips, device=self.device)
        else:
            w = torch.as_tensor(weights, dtype=torch.float32)
            if w.shape != (self.num_clips,) or not torch.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
                raise ValueError(
                    f"MotionLibrary: expected {self.num_clips} non-negative weights with a positive sum, "
                    f"found {weights}"
                )
            self.weights = w.to(self.device)
        self._uniform = weights is None

    def body_indices(self, names: Sequence[str]) -> list[int]:
        """Positions of ``names`` along the body axis; a missing name fails naming it."""
        missing = [n for n in names if n not in self.body_names]
        if missing:
            raise MotionFormatError(
                f"MotionLibrary: body name(s) {missing} not in the motion (found {self.body_names})"
            )
        return [self.body_names.index(n) for n in names]

    def state_at_frame(
        self, clip_ids: torch.Tensor, frame_ids: torch.Tensor, alpha: torch.Tensor | None = None
    ) -> MotionState:
        """The stored frames ``frame_ids [N]`` (clamped to each clip) of clips ``clip_ids [N]``, or with
        ``alpha [N]`` in [0, 1] the point that far towards the next frame: lerp, slerp for orientations."""
        last = self.num_frames[clip_ids] - 1
        i0 = torch.minimum(frame_ids.clamp_min(0), last)
        a = self.frame_offsets[clip_ids] + i0
        if alpha is None:
            return MotionState(
                self.joint_pos[a], self.joint_vel[a], self.body_pos_w[a], self.body_quat_w[a],
                self.body_lin_vel_w[a], self.body_ang_vel_w[a],
            )
        b = self.frame_offsets[clip_ids] + torch.minimum(i0 + 1, last)
        w2 = alpha[:, None]
        w3 = alpha[:, None, None]
        lerp = lambda x, w: torch.lerp(x[a], x[b], w)  # noqa: E731
        return MotionState(
            lerp(self.joint_pos, w2),
            lerp(self.joint_vel, w2),
            lerp(self.body_pos_w, w3),
            slerp(self.body_quat_w[a], self.body_quat_w[b], w3),
            lerp(self.body_lin_vel_w, w3),
            lerp(self.body_ang_vel_w, w3),
        )

    def state_at(self, clip_ids: torch.Tensor, times: torch.Tensor) -> MotionState:
        """The reference at ``times [N]`` seconds, clamped to ``[0, duration]``: lerp between the two
        neighbouring frames, slerp for orientations. The frame position ``times x fps`` is taken in
        float64, so a time given in float64 lands exactly on its frame."""
        last = (self.num_frames[clip_ids] - 1).double()
        frame = torch.minimum((times.double() * self.fps[clip_ids].double()).clamp_min(0.0), last)
        i0 = frame.floor()
        return self.state_at_frame(clip_ids, i0.long(), (frame - i0).float())

    def sample_clips(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """``n`` clip ids ``[n]`` long, uniform or by ``weights``."""
        if self._uniform:
            return torch.randint(self.num_clips, (n,), generator=generator, device=self.device)
        return torch.multinomial(self.weights, n, replacement=True, generator=generator)

    def sample_times(self, clip_ids: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Start times ``[N]`` seconds, uniform in ``[0, duration)`` of each clip (0 for one-frame clips)."""
        u = torch.rand(clip_ids.shape, generator=generator, device=self.device)
        return u * self.durations[clip_ids]
