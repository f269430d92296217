"""Terms of the musculoskeletal tracking task: muscle excitations as actions, muscle states as
observations, joint and root-velocity tracking and an effort penalty as rewards, and the motion
command with the body's joint couplings kept at resets.

Muscle quantities are MuJoCo's, per actuator, in ctrl order: ``act`` (activation in [0, 1], the state of
the first-order activation dynamics), ``actuator_length`` (the tendon's length [m]), ``actuator_velocity``
[m/s] and ``actuator_force`` [N] (negative: a muscle pulls).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import torch

from locomimic.managers.manager_term_config import ActionTermCfg
from locomimic.scene import SceneEntityCfg
from locomimic.scene.entity import resolve_expr
from locomimic.scene.entity_data import as_index
from locomimic.tasks.tracking.mdp.commands import MotionCommand, MotionCommandCfg

_ROBOT = SceneEntityCfg("robot")

__all__ = [
    "MuscleExcitationAction", "MuscleExcitationActionCfg", "MyoMotionCommand", "MyoMotionCommandCfg",
    "motion_anchor_vel_exp", "motion_joint_pos_exp", "motion_joint_vel_exp", "muscle_activation",
    "muscle_activation_l2", "muscle_force", "muscle_length", "muscle_velocity",
]


def _muscles(env, entity_name: str) -> list[int]:
    """Model actuator ids of the entity's muscles, in ctrl order; fails if it has none."""
    entity = env.scene[entity_name]
    model = env.sim.mj_model
    ids = [a for a in entity.actuator_ids if int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_MUSCLE)]
    if not ids:
        raise ValueError(f"entity {entity_name!r} has no muscle actuators")
    return ids


# ---------------------------------------------------------------------- actions
class MuscleExcitationAction:
    """Muscle excitations ``clip(offset + scale * action, 0, 1)`` written to ``ctrl`` once per env step.

    The default (scale 1, offset 0) is MuscleMimic's convention: the policy's output is the excitation
    itself, a negative output relaxes the muscle (MuJoCo clamps a muscle's control to [0, 1] too).
    """

    def __init__(self, cfg: MuscleExcitationActionCfg, env):
        self.cfg = cfg
        entity = env.scene[cfg.entity_name]
        owner = f"actions: entity {cfg.entity_name!r}"
        muscles = set(_muscles(env, cfg.entity_name))
        names = entity.actuator_names
        idx = [i for i in resolve_expr(cfg.muscle_names, names, "muscle", owner) if entity.actuator_ids[i] in muscles]
        self.muscle_names = [names[i] for i in idx]
        self._ctrl_ids = as_index([entity.actuator_ids[i] for i in idx], env.device)
        self._ctrl = env.sim.data.ctrl
        self.raw_actions = torch.zeros(env.num_envs, len(idx), device=env.device)
        self.processed_actions = torch.zeros_like(self.raw_actions)
        """The excitations, ``[N, M]`` in [0, 1]."""

    @property
    def action_dim(self) -> int:
        return self.raw_actions.shape[1]

    def process(self, actions: torch.Tensor) -> None:
        self.raw_actions.copy_(actions)
        lo, hi = self.cfg.excitation_range
        self.processed_actions.copy_((self.cfg.offset + self.cfg.scale * actions).clamp(lo, hi))

    def apply(self) -> None:
        self._ctrl[:, self._ctrl_ids] = self.processed_actions

    def reset(self, env_mask: torch.Tensor) -> None:
        self.raw_actions.masked_fill_(env_mask.unsqueeze(-1), 0.0)

    def export_metadata(self) -> dict:
        """The action layout for a deployment stack (picked up by ``locomimic.export.env_metadata``)."""
        lo, hi = self.cfg.excitation_range
        return {
            "action_names": list(self.muscle_names),
            "action_type": "muscle_excitation",
            "action_range": [float(lo), float(hi)],
            "action_scale": [float(self.cfg.scale)] * self.action_dim,
            "action_offset": [float(self.cfg.offset)] * self.action_dim,
        }


@dataclass(kw_only=True)
class MuscleExcitationActionCfg(ActionTermCfg):
    class_type: type = MuscleExcitationAction
    """The action term this config builds."""
    muscle_names: tuple[str, ...] = (".*",)
    """Regexes (full match) of the actuators driven; only muscles among them are."""
    scale: float = 1.0
    """Excitation per unit of action."""
    offset: float = 0.0
    """``excitation = clip(offset + scale * action, *excitation_range)``."""
    excitation_range: tuple[float, float] = (0.0, 1.0)
    """Clip of the excitations: MuJoCo's muscles take [0, 1]."""


# ---------------------------------------------------------------------- observations
class _MuscleTerm:
    """Base of the per-muscle observations: the entity's muscles resolved once, ``[N, M]`` views."""

    def __init__(self, cfg, env):
        ids = _muscles(env, cfg.params.get("entity_cfg", _ROBOT).name)
        model = env.sim.mj_model
        self._actuators = as_index(ids, env.device)
        self._act = as_index([int(model.actuator_actadr[a]) for a in ids], env.device)

    def __call__(self, env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
        raise NotImplementedError


class muscle_activation(_MuscleTerm):
    """Muscle activations in [0, 1], ``[N, M]``."""

    def __call__(self, env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
        return env.sim.data.act[:, self._act]


class muscle_length(_MuscleTerm):
    """Muscle-tendon lengths [m], ``[N, M]``."""

    def __call__(self, env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
        return env.sim.data.actuator_length[:, self._actuators]


class muscle_velocity(_MuscleTerm):
    """Muscle-tendon lengthening velocities [m/s], ``[N, M]``."""

    def __call__(self, env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
        return env.sim.data.actuator_velocity[:, self._actuators]


class muscle_force(_MuscleTerm):
    """Muscle forces [N] (negative: pulling), ``[N, M]``."""

    def __call__(self, env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
        return env.sim.data.actuator_force[:, self._actuators]


# ---------------------------------------------------------------------- rewards
def _command(env, command_name: str) -> MotionCommand:
    return env.command_manager.get_term(command_name)


def motion_joint_pos_exp(env, command_name: str, std: float) -> torch.Tensor:
    """``exp(-mean_j (q_ref - q)^2 / std^2)`` over every joint (MuscleMimic's qpos term)."""
    cmd = _command(env, command_name)
    err = (cmd.joint_pos - cmd.robot.data.joint_pos).square().mean(-1)
    return torch.exp(-err / std**2)


def motion_joint_vel_exp(env, command_name: str, std: float) -> torch.Tensor:
    """``exp(-mean_j (qdot_ref - qdot)^2 / std^2)`` over every joint (MuscleMimic's qvel term)."""
    cmd = _command(env, command_name)
    err = (cmd.joint_vel - cmd.robot.data.joint_vel).square().mean(-1)
    return torch.exp(-err / std**2)


class motion_anchor_vel_exp:
    """``exp(-err / std^2)`` of the anchor's horizontal velocity and yaw rate (MuscleMimic's root velocity
    term): ``err = |v_ref,xy - v_xy|^2 + (w_ref,z - w_z)^2``, world frame."""

    def __init__(self, cfg, env):
        cmd = _command(env, cfg.params["command_name"])
        self._robot_anchor = cmd.robot.body_names.index(cmd.anchor_body_name)
        self._motion_anchor = cmd.motion.body_indices([cmd.anchor_body_name])[0]

    def __call__(self, env, command_name: str, std: float) -> torch.Tensor:
        cmd = _command(env, command_name)
        data = cmd.robot.data
        lin = cmd.ref.body_lin_vel_w[:, self._motion_anchor, :2] - data.body_lin_vel_w[:, self._robot_anchor, :2]
        yaw = cmd.ref.body_ang_vel_w[:, self._motion_anchor, 2] - data.body_ang_vel_w[:, self._robot_anchor, 2]
        return torch.exp(-(lin.square().sum(-1) + yaw.square()) / std**2)


class muscle_activation_l2(_MuscleTerm):
    """Effort: the mean over muscles of the squared activation, ``[N]`` in [0, 1]."""

    def __call__(self, env, entity_cfg: SceneEntityCfg = _ROBOT) -> torch.Tensor:
        return env.sim.data.act[:, self._act].square().mean(-1)


# ---------------------------------------------------------------------- the motion command
class MyoMotionCommand(MotionCommand):
    """The tracking task's motion command for MyoFullBody: the retargeted walk by default, and resets
    that keep the joint couplings.

    The reference state initialisation adds independent noise to every joint; for a coupled joint (a
    vertebra, the shoulder girdle, the knee's translations) that breaks its equality constraint, which
    the solver would then snap back with large forces. After the parent's write, every coupled joint is
    set from its (noisy) driver.
    """

    def __init__(self, cfg: MyoMotionCommandCfg, env):
        if cfg.motion_file is None and getattr(env.cfg, "motion_file", None) is None:
            from locomimic.motions.retarget import default_walk_clip_path

            cfg = dataclasses.replace(cfg, motion_file=str(default_walk_clip_path()))
        super().__init__(cfg, env)
        from locomimic.robots.myofullbody.couplings import JointCoupling

        self._coupling = JointCoupling.of(env.sim.mj_model, [f"{cfg.entity_name}/{n}" for n in self.robot.joint_names])

    def _write_robot_state(self, env_mask: torch.Tensor) -> None:
        super()._write_robot_state(env_mask)
        data = self.robot.data
        data.write_joint_state(self._coupling.apply(data.joint_pos), env_mask=env_mask)


@dataclass(kw_only=True)
class MyoMotionCommandCfg(MotionCommandCfg):
    class_type: type = MyoMotionCommand
    """The G1 motion command, resets passed through the body's joint couplings."""
