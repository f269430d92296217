"""Finite-state expert for the passive walker, batched over worlds in torch.

One leg swings while the other stands. Per world, at the control rate:

* Hip: the target is ``+hip_amplitude`` while the right leg swings and ``-hip_amplitude`` while the
  left one does (``hip`` is right-leg pitch minus left-leg pitch). The swing passes to the other leg
  when the swing foot touches down while the stance leg's pitch is negative (stance foot behind
  the hip).
* Knees: the stance knee is extended (0). The swing knee retracts to ``knee_retract`` while the
  stance foot is down and the swing leg's pitch is negative, and re-extends once that pitch
  exceeds ``knee_extend_pitch``; in between it keeps its last target.

Leg pitches follow :mod:`locomimic.robots.passive_walker`: positive when the foot is ahead (+x,
downhill) of the hip. :func:`rollout_expert` runs the expert on plain MuJoCo (CPU, one world) for
tests and plots; batched collection on MuJoCo Warp builds :class:`WalkerState` from the env's
tensors with :func:`walker_expert_state`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
import torch

from locomimic.robots.passive_walker import (
    ACTION_JOINT_NAMES,
    ACTION_LIMITS,
    FOOT_RADIUS,
    FOOT_SITE_NAMES,
    HIP,
    INIT_FORWARD_SPEED,
    JOINT_NAMES,
    LEFT_KNEE,
    RIGHT_KNEE,
    SLOPE_RAD,
    TORSO_PITCH,
    leg_pitch,
    walker_observation,
    walker_scene_spec,
)

LEFT, RIGHT = 0, 1
FALL_HEIGHT = 0.5
"""The walker has fallen when the torso centre is below this height [m] ..."""
FALL_PITCH = 0.8
"""... or when |torso pitch| exceeds this [rad] (the write-up's termination)."""
FOOT_CONTACT_HEIGHT = 0.005
"""A foot counts as down when its sphere's lowest point is below this height [m]."""


@dataclass(kw_only=True)
class WalkerExpertCfg:
    hip_amplitude: float = 0.5
    """Hip target magnitude [rad]. The original code used 0.5 (the write-up says 0.3); 0.5 walks
    robustly with the default hip gains, 0.3 needs others."""
    knee_retract: float = -0.25
    """Swing-knee target while retracted [m] (negative shortens the leg)."""
    knee_extend_pitch: float = 0.1
    """Swing-leg pitch [rad] above which the swing knee re-extends."""
    control_decimation: int = 5
    """Physics steps per expert call: 5 x 1 ms = 200 Hz (1 to 10 walk the same)."""

    def __post_init__(self) -> None:
        hip_max, knee_max = ACTION_LIMITS[0], ACTION_LIMITS[1]
        if not 0.0 < self.hip_amplitude <= hip_max:
            raise ValueError(f"WalkerExpertCfg.hip_amplitude: expected in (0, {hip_max}], got {self.hip_amplitude}")
        if not -knee_max <= self.knee_retract < 0.0:
            raise ValueError(f"WalkerExpertCfg.knee_retract: expected in [-{knee_max}, 0), got {self.knee_retract}")
        if self.control_decimation < 1:
            raise ValueError(f"WalkerExpertCfg.control_decimation: expected >= 1, got {self.control_decimation}")


class WalkerState(NamedTuple):
    """What the expert reads, batched over worlds."""

    leg_pitch: torch.Tensor
    """[N, 2] (left, right) world pitch [rad], positive with the foot ahead of the hip."""
    foot_contact: torch.Tensor
    """[N, 2] bool, (left, right) foot on the ground."""


def walker_expert_state(
    joint_pos: torch.Tensor, foot_height: torch.Tensor, contact_height: float = FOOT_CONTACT_HEIGHT
) -> WalkerState:
    """Expert input from joint positions ``[N, 7]`` (``JOINT_NAMES`` order) and foot heights ``[N, 2]``.

    ``foot_height`` is the lowest point of each foot sphere above the floor (site z - radius).
    """
    return WalkerState(leg_pitch=leg_pitch(joint_pos), foot_contact=foot_height < contact_height)


class WalkerExpert:
    """The FSM above for ``num_envs`` worlds; call it once per control step with the current state."""

    def __init__(self, num_envs: int, device: torch.device | str = "cpu", cfg: WalkerExpertCfg | None = None):
        self.cfg = cfg or WalkerExpertCfg()
        self.num_envs = num_envs
        self.device = torch.device(device)
        self._envs = torch.arange(num_envs, device=self.device)
        self.swing_leg = torch.full((num_envs,), RIGHT, dtype=torch.long, device=self.device)
        """[N] which leg swings (LEFT = 0, RIGHT = 1)."""
        self.knee_target = torch.zeros(num_envs, 2, device=self.device)
        """[N, 2] (left, right) knee targets [m]."""

    def reset(self, env_ids: torch.Tensor | None = None) -> None:
        """Right leg swinging, knees extended, for ``env_ids`` (indices or a bool mask; all when None)."""
        if env_ids is not None and env_ids.dtype == torch.bool:  # masked: no host sync
            self.swing_leg.masked_fill_(env_ids, RIGHT)
            self.knee_target.masked_fill_(env_ids.unsqueeze(-1), 0.0)
            return
        ids = slice(None) if env_ids is None else env_ids
        self.swing_leg[ids] = RIGHT
        self.knee_target[ids] = 0.0

    def __call__(self, state: WalkerState) -> torch.Tensor:
        """Joint targets ``[N, 3]`` in ``ACTION_JOINT_NAMES`` order (hip, left_knee, right_knee)."""
        cfg, envs = self.cfg, self._envs
        pitch, contact = state.leg_pitch, state.foot_contact

        swing = self.swing_leg
        touchdown = contact[envs, swing] & (pitch[envs, 1 - swing] < 0.0)
        self.swing_leg.copy_(torch.where(touchdown, 1 - swing, swing))
        swing = self.swing_leg
        stance = 1 - swing

        self.knee_target[envs, stance] = 0.0
        swing_pitch = pitch[envs, swing]
        swing_knee = self.knee_target[envs, swing]
        retract = contact[envs, stance] & (swing_pitch < 0.0)
        swing_knee = torch.where(retract, torch.full_like(swing_knee, cfg.knee_retract), swing_knee)
        swing_knee = torch.where(swing_pitch > cfg.knee_extend_pitch, torch.zeros_like(swing_knee), swing_knee)
        self.knee_target[envs, swing] = swing_knee

        hip = torch.where(swing == RIGHT, cfg.hip_amplitude, -cfg.hip_amplitude).to(self.knee_target.dtype)
        return torch.stack((hip, self.knee_target[:, LEFT], self.knee_target[:, RIGHT]), dim=-1)


def rollout_expert(
    duration_s: float = 10.0,
    seed: int | None = 0,
    *,
    slope_rad: float = SLOPE_RAD,
    cfg: WalkerExpertCfg | None = None,
    init_speed: float = INIT_FORWARD_SPEED,
) -> dict[str, np.ndarray]:
    """Run the expert on plain MuJoCo (one world, CPU) until ``duration_s`` or a fall.

    ``seed`` perturbs the start (forward speed +-0.2 m/s, hip angle +-0.05 rad, pitch rate +-0.2
    rad/s); ``None`` starts exactly from the initial state. Returns arrays logged at the control
    rate, row k holding the state the expert saw at ``t[k]`` and the targets it answered:
    ``t, x, z`` (torso centre), ``x_vel, pitch, hip, knees [T, 2], leg_pitch [T, 2],
    foot_height [T, 2], foot_contact [T, 2], swing_leg, com [T, 2]`` (whole-body x, z),
    ``obs [T, 11], actions [T, 3]``; and scalars ``fell``, ``steps`` (swing changes).
    """
    cfg = cfg or WalkerExpertCfg()
    model = walker_scene_spec(slope_rad).compile()
    data = mujoco.MjData(model)
    qpos_adr = [int(model.joint(n).qposadr[0]) for n in JOINT_NAMES]
    dof_adr = [int(model.joint(n).dofadr[0]) for n in JOINT_NAMES]
    ctrl_ids = [int(model.actuator(n).id) for n in ACTION_JOINT_NAMES]
    site_ids = [int(model.site(n).id) for n in FOOT_SITE_NAMES]
    torso = int(model.body("torso").id)

    data.qvel[dof_adr[0]] = init_speed
    if seed is not None:
        rng = np.random.default_rng(seed)
        data.qvel[dof_adr[0]] += rng.uniform(-0.2, 0.2)
        data.qpos[qpos_adr[HIP]] += rng.uniform(-0.05, 0.05)
        data.qvel[dof_adr[TORSO_PITCH]] += rng.uniform(-0.2, 0.2)
    mujoco.mj_forward(model, data)

    expert = WalkerExpert(1, "cpu", cfg)
    n_ctrl = int(round(duration_s / (model.opt.timestep * cfg.control_decimation)))
    keys = ("t", "x", "z", "x_vel", "com", "joint_pos", "joint_vel")
    rows: dict[str, list] = {k: [] for k in (*keys, "foot_height", "foot_contact", "swing_leg", "actions")}
    fell = False
    for _ in range(n_ctrl):
        joint_pos = torch.tensor(data.qpos[qpos_adr], dtype=torch.float32)[None]
        joint_vel = torch.tensor(data.qvel[dof_adr], dtype=torch.float32)[None]
        foot_height = torch.tensor(data.site_xpos[site_ids, 2] - FOOT_RADIUS, dtype=torch.float32)[None]
        state = walker_expert_state(joint_pos, foot_height)
        action = expert(state)
        rows["t"].append(data.time)
        rows["x"].append(data.xpos[torso, 0])
        rows["z"].append(data.xpos[torso, 2])
        rows["x_vel"].append(data.qvel[dof_adr[0]])
        rows["com"].append(data.subtree_com[torso, [0, 2]].copy())
        rows["joint_pos"].append(joint_pos[0])
        rows["joint_vel"].append(joint_vel[0])
        rows["foot_height"].append(foot_height[0])
        rows["foot_contact"].append(state.foot_contact[0])
        rows["swing_leg"].append(int(expert.swing_leg[0]))
        rows["actions"].append(action[0])

        data.ctrl[ctrl_ids] = action[0].numpy()
        for _ in range(cfg.control_decimation):
            mujoco.mj_step(model, data)
        fell = data.xpos[torso, 2] < FALL_HEIGHT or abs(data.qpos[qpos_adr[TORSO_PITCH]]) > FALL_PITCH
        if fell:
            break

    joint_pos = torch.stack(rows.pop("joint_pos"))
    joint_vel = torch.stack(rows.pop("joint_vel"))
    log = {k: np.asarray(torch.stack(v).numpy() if torch.is_tensor(v[0]) else v) for k, v in rows.items()}
    log["pitch"] = joint_pos[:, TORSO_PITCH].numpy()
    log["hip"] = joint_pos[:, HIP].numpy()
    log["knees"] = joint_pos[:, [LEFT_KNEE, RIGHT_KNEE]].numpy()
    log["leg_pitch"] = leg_pitch(joint_pos).numpy()
    log["obs"] = walker_observation(joint_pos, joint_vel).numpy()
    log["fell"] = np.asarray(fell)
    log["steps"] = np.asarray(int(np.count_nonzero(np.diff(log["swing_leg"]))))
    return log
