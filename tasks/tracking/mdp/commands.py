"""The motion command: the reference the robot tracks, read from a motion clip at each world's clock.

Every world has its own clip and clock. The clips are a dataset (``motion_file``: a file, folder,
glob or manifest, :mod:`locomimic.motions.dataset`) held in one flat frame buffer with per-clip
offsets (:class:`~locomimic.motions.MotionLibrary`), so a step costs the same for one clip or a
thousand; :mod:`.segments` keeps the per-clip statistics. The clock is exact: a start frame of the clip plus a count
of env steps, one step being ``step_dt x fps`` frames held as a fraction, so the reference lands on
its stored frames without float drift however long the episode. :meth:`MotionCommand._update`
advances the clock by one step and refreshes the reference; a world whose clip has run out restarts
at a new start point (its robot re-initialized from the reference there, as BeyondMimic does, so an
episode can outlast a clip). On reset the robot is written to the reference at a sampled start, plus noise.
The command writes only the robot's ``qpos`` / ``qvel``: the env recomputes the kinematics once,
after the resets and the clock (see :mod:`locomimic.envs.manager_based_rl_env`).

Frames: ``*_w`` quantities are world frame. The *anchor* is one body (the torso) whose pose the
policy sees relative to the robot's. The *relative* reference (``body_pos_relative_w``,
``body_quat_relative_w``) is the reference re-expressed around the robot's current anchor: turned
by the heading difference of the two anchors and shifted to the robot anchor's ``x, y`` (keeping
the reference height), so body tracking rewards ignore global drift.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Literal

import mujoco
import torch

from locomimic.deploy.motion_file import split_clip_name
from locomimic.managers.command_manager import CommandTerm
from locomimic.managers.manager_term_config import CommandTermCfg
from locomimic.motions import MotionLibrary, MotionState, load_npz
from locomimic.motions.dataset import ClipSpec, load_clips, resolve_clips, select_clips
from locomimic.tasks.tracking.mdp.sampling import MotionSampler
from locomimic.tasks.tracking.mdp.segments import ClipSegments
from locomimic.utils import math as lm

_POSE_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")

TRACKED_BODY_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip_roll_link", "left_knee_link", "left_ankle_roll_link",
    "right_hip_roll_link", "right_knee_link", "right_ankle_roll_link",
    "torso_link",
    "left_shoulder_roll_link", "left_elbow_link", "left_wrist_yaw_link",
    "right_shoulder_roll_link", "right_elbow_link", "right_wrist_yaw_link",
)
"""BeyondMimic's 14 tracked G1 bodies."""


class MotionCommand(CommandTerm):
    cfg: MotionCommandCfg

    def export_metadata(self) -> dict:
        """What a deployment stack needs besides the joints: picked up by ``locomimic.export.env_metadata``."""
        return {
            "anchor_body_name": self.anchor_body_name,
            "body_names": list(self.body_names),
            "motion_files": list(dict.fromkeys(split_clip_name(n)[0] for n in self.clip_names)),
            "motion_clips": list(self.clip_names),
        }

    @property
    def motion_files(self) -> list[Path]:
        """The clips' files, each once, in clip order."""
        return list(dict.fromkeys(c.path for c in self.clips))

    error_units = {
        "error_anchor_pos": "m", "error_anchor_rot": "rad", "error_body_pos": "m", "error_body_rot": "rad",
        "error_body_lin_vel": "m/s", "error_body_ang_vel": "rad/s",
        "error_joint_pos": "rad", "error_joint_vel": "rad/s",
    }
    """Units of :meth:`tracking_errors` (body errors are means over the tracked bodies, joint errors over joints)."""

    def __init__(self, cfg: MotionCommandCfg, env):
        super().__init__(cfg, env)
        self.robot = env.scene[cfg.entity_name]
        names = self.robot.body_names
        owner = f"commands: MotionCommandCfg (entity {cfg.entity_name!r})"
        missing = [n for n in (cfg.anchor_body_name, *cfg.body_names) if n not in names]
        if missing:
            raise ValueError(f"{owner}: bodies {missing} are not in the robot (bodies: {names})")
        self.body_names = list(cfg.body_names)
        self.anchor_body_name = cfg.anchor_body_name
        root = names[0]
        motion_bodies = list(dict.fromkeys((root, cfg.anchor_body_name, *cfg.body_names)))
        self.clips: list[ClipSpec] = motion_dataset(cfg, getattr(env.cfg, "motion_file", None))
        self.clip_names = [c.name for c in self.clips]
        """The clips' names, in clip id order (:attr:`clip_ids` index them)."""
        robot = functools.cache(self._robot_model)
        clips = load_clips(self.clips, lambda path: load_npz(path, self.robot.joint_names, motion_bodies,
                                                             cfg.quat_order, cfg.check_kinematics, robot))
        self.motion = MotionLibrary(clips, self.device, joint_names=self.robot.joint_names, body_names=motion_bodies,
                                    weights=[c.weight for c in self.clips])
        dev = self.device
        idx = lambda xs: torch.tensor(xs, dtype=torch.long, device=dev)  # noqa: E731
        self._robot_body_ids = idx([names.index(n) for n in cfg.body_names])  # into the robot's bodies
        self._robot_anchor_id = names.index(cfg.anchor_body_name)
        self._motion_body_ids = idx(self.motion.body_indices(cfg.body_names))  # into the motion's bodies
        self._motion_anchor_id = self.motion.body_indices([cfg.anchor_body_name])[0]
        self._motion_root_id = self.motion.body_indices([root])[0]
        self.sampler = MotionSampler(
            self.motion.durations, self.motion.weights, cfg.sampling_mode, cfg.adaptive_bin_s,
            cfg.adaptive_kernel_size, cfg.adaptive_lambda, cfg.adaptive_uniform_ratio, cfg.adaptive_alpha,
        )
        n = self.num_envs
        self.clip_ids = torch.zeros(n, dtype=torch.long, device=dev)
        self.start_frame = torch.zeros(n, dtype=torch.long, device=dev)
        """The frame of its clip where each world's clock started."""
        self.steps = torch.zeros(n, dtype=torch.long, device=dev)
        """Env steps since then."""
        # one env step is num / den frames of each clip (a denominator up to 1e6 is exact for the usual rates)
        per_step = [Fraction(env.step_dt * fps).limit_denominator(10**6) for fps in self.motion.fps.tolist()]
        self._step_num = idx([f.numerator for f in per_step])  # [C]
        self._step_den = idx([f.denominator for f in per_step])  # [C]
        self.ref: MotionState = self.motion.state_at_frame(self.clip_ids, self.start_frame)
        """The reference at the clock, every motion body (see :attr:`body_pos_w` for the tracked ones)."""
        self._pose_lo, self._pose_hi = _ranges(cfg.pose_range, dev)
        self._vel_lo, self._vel_hi = _ranges(cfg.velocity_range, dev)
        self.segments = ClipSegments(n, self.motion.num_clips, dev)
        """The clip segments that ended in each step, and their per-clip sums (``locomimic-eval``, the logs)."""
        keys = (*self.error_units, "sampling_entropy")
        self._metric_table = torch.zeros(n, len(keys), device=dev)
        self.metrics.update({key: self._metric_table[:, k] for k, key in enumerate(keys)})  # views of one table

    def _robot_model(self) -> tuple[mujoco.MjModel, str]:
        """The tracking robot alone, compiled, and its model name: it checks a clip whose joint names are
        neither the G1's nor MyoFullBody's (a robot of a third-party package)."""
        spec = self.robot.cfg.spec_fn()
        return spec.compile(), spec.modelname or self.cfg.entity_name

    # ------------------------------------------------------------------ the command and the reference
    @property
    def command(self) -> torch.Tensor:
        """Reference joint positions and velocities, ``[N, 2 J]``."""
        return torch.cat((self.ref.joint_pos, self.ref.joint_vel), dim=-1)

    @property
    def joint_pos(self) -> torch.Tensor:  # [N, J]
        return self.ref.joint_pos

    @property
    def joint_vel(self) -> torch.Tensor:  # [N, J]
        return self.ref.joint_vel

    @property
    def root_pos_w(self) -> torch.Tensor:  # [N, 3] the reference's root (floating base) body
        return self.ref.body_pos_w[:, self._motion_root_id]

    @property
    def root_quat_w(self) -> torch.Tensor:  # [N, 4]
        return self.ref.body_quat_w[:, self._motion_root_id]

    @property
    def anchor_pos_w(self) -> torch.Tensor:  # [N, 3]
        return self.ref.body_pos_w[:, self._motion_anchor_id]

    @property
    def anchor_quat_w(self) -> torch.Tensor:  # [N, 4]
        return self.ref.body_quat_w[:, self._motion_anchor_id]

    @property
    def body_pos_w(self) -> torch.Tensor:  # [N, B, 3]
        return self.ref.body_pos_w[:, self._motion_body_ids]

    @property
    def body_quat_w(self) -> torch.Tensor:  # [N, B, 4]
        return self.ref.body_quat_w[:, self._motion_body_ids]

    @property
    def body_lin_vel_w(self) -> torch.Tensor:  # [N, B, 3]
        return self.ref.body_lin_vel_w[:, self._motion_body_ids]

    @property
    def body_ang_vel_w(self) -> torch.Tensor:  # [N, B, 3]
        return self.ref.body_ang_vel_w[:, self._motion_body_ids]

    def _alignment(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Shift ``[N, 1, 3]`` and heading turn ``[N, 1, 4]`` taking the reference anchor to the robot's."""
        shift = torch.cat((self.robot_anchor_pos_w[:, :2], self.anchor_pos_w[:, 2:]), dim=-1)
        turn = lm.yaw_quat(lm.quat_mul(self.robot_anchor_quat_w, lm.quat_conjugate(self.anchor_quat_w)))
        return shift.unsqueeze(1), turn.unsqueeze(1)

    @property
    def body_pos_relative_w(self) -> torch.Tensor:
        """Reference body positions around the robot's anchor, ``[N, B, 3]``."""
        shift, turn = self._alignment()
        offset = self.body_pos_w - self.anchor_pos_w.unsqueeze(1)
        return shift + lm.quat_apply(turn.expand(-1, offset.shape[1], -1), offset)

    @property
    def body_quat_relative_w(self) -> torch.Tensor:
        """Reference body orientations turned by the anchors' heading difference, ``[N, B, 4]``."""
        _, turn = self._alignment()
        quat = self.body_quat_w
        return lm.quat_mul(turn.expand(-1, quat.shape[1], -1), quat)

    # ------------------------------------------------------------------ the robot's side
    @property
    def robot_anchor_pos_w(self) -> torch.Tensor:  # [N, 3]
        return self.robot.data.body_pos_w[:, self._robot_anchor_id]

    @property
    def robot_anchor_quat_w(self) -> torch.Tensor:  # [N, 4]
        return self.robot.data.body_quat_w[:, self._robot_anchor_id]

    @property
    def robot_body_pos_w(self) -> torch.Tensor:  # [N, B, 3]
        return self.robot.data.body_pos_w[:, self._robot_body_ids]

    @property
    def robot_body_quat_w(self) -> torch.Tensor:  # [N, B, 4]
        return self.robot.data.body_quat_w[:, self._robot_body_ids]

    @property
    def robot_body_lin_vel_w(self) -> torch.Tensor:  # [N, B, 3]
        return self.robot.data.body_lin_vel_w[:, self._robot_body_ids]

    @property
    def robot_body_ang_vel_w(self) -> torch.Tensor:  # [N, B, 3]
        return self.robot.data.body_ang_vel_w[:, self._robot_body_ids]

    @property
    def sampling_probabilities(self) -> torch.Tensor:
        """``[num_bins]`` distribution of episode start bins (see :class:`MotionSampler`); the sampler's
        buffer, updated in place: ``clone()`` it to keep a snapshot."""
        return self.sampler.probabilities()

    # ------------------------------------------------------------------ the clock
    def _ticks(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Each world's clock exactly, in ``1 / den`` frames of its clip: ``(ticks, den, end)``, all
        ``[N]`` long, with ``end`` the clip's last frame in ticks."""
        den = self._step_den[self.clip_ids]
        ticks = self.start_frame * den + self.steps * self._step_num[self.clip_ids]
        return ticks, den, (self.motion.num_frames[self.clip_ids] - 1) * den

    @property
    def motion_time(self) -> torch.Tensor:
        """Seconds since the first frame of each world's clip, ``[N]`` float64; held at the clip's end."""
        ticks, den, end = self._ticks()
        return torch.minimum(ticks, end).double() / (den * self.motion.fps[self.clip_ids].double())

    def set_motion_time(self, times: torch.Tensor, env_mask: torch.Tensor | None = None) -> None:
        """Restart the clocks of ``env_mask`` (default all) at ``times [N]`` seconds of their clips, rounded
        to the nearest frame (BeyondMimic starts episodes on frames too), and read the reference there."""
        frame = (times.double() * self.motion.fps[self.clip_ids].double()).round().long().clamp_min(0)
        frame = torch.minimum(frame, self.motion.num_frames[self.clip_ids] - 1)
        mask = torch.ones_like(self.steps, dtype=torch.bool) if env_mask is None else env_mask
        self.start_frame.copy_(torch.where(mask, frame, self.start_frame))
        self.steps.masked_fill_(mask, 0)
        self._look_up_reference()

    def compute(self, dt: float) -> None:
        """The clock; the motion command never resamples on a timer."""
        self._update(dt)

    def _update(self, dt: float) -> None:
        """One env step of every clock (``dt`` is the env's ``step_dt``, fixed at construction)."""
        self.sampler.step()
        self.steps += 1
        if self.cfg.restart_at_motion_end:
            ticks, _, end = self._ticks()
            due = ticks > end
            self.segments.step(due, self.clip_ids, self.steps - 1, dt)  # the steps before this one
            self._resample(due)
        else:
            self.segments.step(None, self.clip_ids, self.steps, dt)
            self._look_up_reference()  # held at the last frame

    def reset(self, env_mask: torch.Tensor, terminated: torch.Tensor) -> dict[str, torch.Tensor]:
        """Count the failures (``terminated``) among ``env_mask`` at their motion time, then start anew."""
        failed = env_mask & terminated
        self.sampler.record_failures(self.clip_ids, self.motion_time, failed)
        self.segments.end_episodes(env_mask, failed, self.clip_ids, self.steps)
        return super().reset(env_mask, terminated)

    def rewind(self) -> None:
        """Before an evaluation's ``env.reset``: the ``sequence`` mode starts over at clip ``w`` for world
        ``w``, and the clocks' segments in progress are dropped (the reset ends none)."""
        self.sampler.rewind()
        self.steps.zero_()
        self.segments.forget()

    def log_summary(self) -> dict[str, float]:
        """Per-clip segment lengths and failure rates since the last call, aggregated over the clips
        (:meth:`ClipSegments.summary`); empty for a single clip, whose episode statistics say it."""
        return {} if self.motion.num_clips == 1 else self.segments.summary()

    def _resample(self, env_mask: torch.Tensor) -> None:
        """New start points for ``env_mask``; the robot there is set to the reference plus noise."""
        clip_ids, times = self.sampler.sample(self.num_envs, env_mask)
        self.clip_ids.copy_(torch.where(env_mask, clip_ids, self.clip_ids))
        self.set_motion_time(times, env_mask)
        self._write_robot_state(env_mask)

    def _look_up_reference(self) -> None:
        """``ref`` at the clock, written in place (a recorded step reads these buffers); a clock past its
        clip's end reads the last frame."""
        ticks, den, end = self._ticks()
        ticks = torch.minimum(ticks, end)
        state = self.motion.state_at_frame(self.clip_ids, ticks // den, (ticks % den).float() / den.float())
        for buf, value in zip(self.ref, state):
            buf.copy_(value)

    def _write_robot_state(self, env_mask: torch.Tensor) -> None:
        n, dev, ref = self.num_envs, self.device, self.ref
        pose = torch.rand(n, 6, device=dev) * (self._pose_hi - self._pose_lo) + self._pose_lo
        vel = torch.rand(n, 6, device=dev) * (self._vel_hi - self._vel_lo) + self._vel_lo
        root = self._motion_root_id
        pos = self.root_pos_w + pose[:, :3]
        quat = lm.quat_mul(lm.quat_from_euler_xyz(pose[:, 3], pose[:, 4], pose[:, 5]), self.root_quat_w)
        lin_vel = ref.body_lin_vel_w[:, root] + vel[:, :3]
        ang_vel = ref.body_ang_vel_w[:, root] + vel[:, 3:]
        data = self.robot.data
        data.write_root_state(pos, quat, lin_vel, ang_vel, env_mask)
        lo, hi = self.cfg.joint_position_range
        joint_pos = ref.joint_pos + torch.rand_like(ref.joint_pos) * (hi - lo) + lo
        limits = data.soft_joint_pos_limits
        joint_pos = torch.maximum(torch.minimum(joint_pos, limits[..., 1]), limits[..., 0])
        data.write_joint_state(joint_pos, ref.joint_vel, env_mask)

    # ------------------------------------------------------------------ metrics
    def tracking_errors(self) -> dict[str, torch.Tensor]:
        """Per-world tracking errors ``[N]``: positions [m], angles [rad], velocities [m/s, rad/s]."""
        data = self.robot.data
        return {
            "error_anchor_pos": (self.anchor_pos_w - self.robot_anchor_pos_w).norm(dim=-1),
            "error_anchor_rot": lm.quat_error_magnitude(self.anchor_quat_w, self.robot_anchor_quat_w),
            "error_body_pos": (self.body_pos_relative_w - self.robot_body_pos_w).norm(dim=-1).mean(-1),
            "error_body_rot": lm.quat_error_magnitude(self.body_quat_relative_w, self.robot_body_quat_w).mean(-1),
            "error_body_lin_vel": (self.body_lin_vel_w - self.robot_body_lin_vel_w).norm(dim=-1).mean(-1),
            "error_body_ang_vel": (self.body_ang_vel_w - self.robot_body_ang_vel_w).norm(dim=-1).mean(-1),
            "error_joint_pos": (self.joint_pos - data.joint_pos).abs().mean(-1),
            "error_joint_vel": (self.joint_vel - data.joint_vel).abs().mean(-1),
        }

    def update_metrics(self, ending: torch.Tensor) -> None:
        """The tracking errors of the step (the same state and reference as the rewards) and the
        sampler's entropy; the worlds of ``ending`` keep the values of their last full step."""
        errors = self.tracking_errors().values()
        entropy = self.sampler.entropy().expand(self.num_envs)
        values = torch.stack((*errors, entropy), dim=-1)
        self._metric_table.copy_(torch.where(ending.unsqueeze(-1), self._metric_table, values))


def motion_dataset(cfg: MotionCommandCfg, env_motion_file=None, default_walk: bool = True) -> list[ClipSpec] | None:
    """The command's clips: of its own ``motion_file``, else the env config's ``env_motion_file``, else (with
    ``default_walk``, else None) the embedded walk; only those matching ``cfg.clips`` where it is set."""
    files = cfg.motion_file if cfg.motion_file is not None else env_motion_file
    if files is None:
        if not default_walk:
            return None
        from locomimic.motions.synth import default_walk_clip_path

        files = default_walk_clip_path()
    return select_clips(resolve_clips(files), cfg.clips)


def _ranges(ranges: dict[str, tuple[float, float]], device) -> tuple[torch.Tensor, torch.Tensor]:
    unknown = set(ranges) - set(_POSE_KEYS)
    if unknown:
        raise ValueError(f"MotionCommandCfg: unknown range keys {sorted(unknown)}; expected some of {_POSE_KEYS}")
    lo = torch.tensor([ranges.get(k, (0.0, 0.0))[0] for k in _POSE_KEYS], device=device)
    hi = torch.tensor([ranges.get(k, (0.0, 0.0))[1] for k in _POSE_KEYS], device=device)
    return lo, hi


@dataclass(kw_only=True)
class MotionCommandCfg(CommandTermCfg):
    class_type: type = MotionCommand
    """The command term class."""
    entity_name: str = "robot"
    """The scene entity that tracks the motion."""
    motion_file: str | list[str] | None = None
    """The clips: an NPZ file, a folder, a glob, a YAML / JSON manifest (file, weight, frames per clip; see
    :mod:`locomimic.motions.dataset`) or a list of these; None: the env config's ``motion_file``, else the
    embedded synthesized walk."""
    clips: list[str] | None = None
    """Only the clips whose name matches one of these shell patterns (``walk_*``, ``dance.npz[0:500]``);
    None: all. ``locomimic-eval clips=...`` sets it."""
    quat_order: Literal["auto", "wxyz", "xyzw"] = "auto"
    """How the files store quaternions when they do not say (``auto``: found by the kinematic check)."""
    check_kinematics: bool = True
    """Check on load that forward kinematics of each file's joints reproduces its bodies: the G1's or
    MyoFullBody's for a file with their joint names, else this command's robot's."""
    anchor_body_name: str = "torso_link"
    """The anchor body: the reference is aligned to the robot at this body's pose."""
    body_names: tuple[str, ...] = TRACKED_BODY_NAMES
    """Tracked bodies, in the order of the body observations and rewards."""
    pose_range: dict[str, tuple[float, float]] = field(
        default_factory=lambda: {"x": (-0.05, 0.05), "y": (-0.05, 0.05), "z": (-0.01, 0.01),
                                 "roll": (-0.1, 0.1), "pitch": (-0.1, 0.1), "yaw": (-0.2, 0.2)}
    )
    """Reset noise on the root pose [m, rad]: offset in the world frame, rotation applied on the left."""
    velocity_range: dict[str, tuple[float, float]] = field(
        default_factory=lambda: {"x": (-0.5, 0.5), "y": (-0.5, 0.5), "z": (-0.2, 0.2),
                                 "roll": (-0.52, 0.52), "pitch": (-0.52, 0.52), "yaw": (-0.78, 0.78)}
    )
    """Reset noise on the root velocity [m/s, rad/s], world frame."""
    joint_position_range: tuple[float, float] = (-0.1, 0.1)
    """Reset noise on the joint positions [rad] (then clamped to the soft limits)."""
    restart_at_motion_end: bool = True
    """A world whose clip ends restarts at a new start point; False holds the last frame instead."""
    sampling_mode: Literal["adaptive", "uniform", "start", "sequence"] = "adaptive"
    """Episode starts, on a clip drawn by weight: ``adaptive`` (toward the clip's bins where episodes fail),
    ``uniform`` over its time bins, or ``start`` (its frame 0); ``sequence``: frame 0 of every clip in turn,
    whatever the weights (evaluation; see :class:`MotionSampler`)."""
    adaptive_bin_s: float = 1.0
    """Width of the adaptive sampling bins [s] (each clip is split evenly into about this width)."""
    adaptive_kernel_size: int = 3
    """A failure raises its own bin and the ``kernel_size - 1`` bins before it."""
    adaptive_lambda: float = 0.8
    """Decay of the smoothing kernel per bin of distance."""
    adaptive_uniform_ratio: float = 0.1
    """Share of the uniform distribution in the adaptive one."""
    adaptive_alpha: float = 0.001
    """Moving-average rate (per env step) of the failure counts."""
