"""MyoFullBody whole-body motion tracking on flat ground (the LocoMimic report's section 4.2).

The tracking managers of the G1 task (motion command, reference state initialisation, adaptive start
sampling, anchor terminations) on a body driven by muscle excitations. Physics as MuscleMimic's MJX
setup: dt 2 ms, 5 substeps (100 Hz policy, so 1000 steps are the report's 10 s truncation), 4 solver and
8 line-search iterations, 96 contacts and 768 constraint rows per world.

Observation groups, for the ``locked_fingers`` variant (J = 82 joints, M = 354 muscles): ``policy`` =
command 2J, anchor pose error 3 + 6, root velocities 3 + 3, joints 2J, last action M, muscle activation,
length, velocity and force 4M = 2113; ``critic`` = the same plus the 17 tracked bodies' positions and
orientations in the robot's anchor frame (17 x 9) = 2266. The full variant (J = 122, M = 416): 2583 / 2736.
:data:`REPORT_OBSERVATION_DIM` and ``docs/musculoskeletal.md`` compare them with the report's 2418.

Rewards: MuscleMimic's ``MimicReward`` terms and weights (its base full-body config), plus an activation
penalty. The env scales every term by the step dt, so each weight is MuscleMimic's per-step weight over
``STEP_DT``: a step's reward is MuscleMimic's, at most 1.21 for perfect tracking, and episode returns
compare with the report's Table 4 (405 over 359 steps).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnvCfg
from locomimic.managers import (
    CommandTermCfg,
    EventTermCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from locomimic.robots import myofullbody as mf
from locomimic.scene import SceneCfg
from locomimic.sim import SimulationCfg
from locomimic.tasks.myofullbody import mdp as mmdp
from locomimic.tasks.tracking import mdp as tmdp
from locomimic.tasks.tracking.tracking_env_cfg import check_observation_dims

COMMAND = "motion"
_CMD = {"command_name": COMMAND}
TIMESTEP = 0.002
DECIMATION = 5
STEP_DT = TIMESTEP * DECIMATION
REPORT_OBSERVATION_DIM = 2418
"""The report's observation (MuscleMimic's, 354 muscles): proprioception 1949 = root height and orientation
5, 82 joint positions, root velocity 6, 82 joint velocities, 5 x 354 muscle signals (length, velocity,
force, excitation, activation), 4 foot touch sensors; plus its goal 469 = 16 sites relative to the pelvis
site in the simulation (position 3, orientation 6, velocity 3 each: 192) and in the reference now and at 4
look-ahead steps of 0.2 s (16 x 3 each, with the root's position 3 and velocity 6 change for the 4: 276),
and the clip's phase 1."""


def observation_dims(variant: mf.Variant = "locked_fingers") -> dict[str, int]:
    """Widths of the ``policy`` and ``critic`` groups for a variant (see the module docstring)."""
    joints, muscles = mf.VARIANTS[variant]["joints"], mf.VARIANTS[variant]["muscles"]
    policy = 2 * joints + 9 + 6 + 2 * joints + muscles + 4 * muscles
    return {"policy": policy, "critic": policy + 9 * len(mf.TRACKED_BODY_NAMES)}


def _per_step(weight: float) -> float:
    """A MuscleMimic per-step reward weight as this env's (which multiplies each term by the step dt)."""
    return weight / STEP_DT


def _tracking(func, weight: float, std: float) -> RewardTermCfg:
    """``weight`` (MuscleMimic's, per step) times ``exp(-err / std**2)`` of the motion command."""
    return RewardTermCfg(func=func, weight=_per_step(weight), params={**_CMD, "std": std})


def muscle_observations() -> dict[str, ObservationTermCfg]:
    return {
        "muscle_activation": ObservationTermCfg(func=mmdp.muscle_activation),
        "muscle_length": ObservationTermCfg(func=mmdp.muscle_length),
        "muscle_velocity": ObservationTermCfg(func=mmdp.muscle_velocity),
        "muscle_force": ObservationTermCfg(func=mmdp.muscle_force),
    }


def tracking_observations() -> dict[str, ObservationGroupCfg]:
    """The actor (``policy``) and critic groups: the G1 task's tracking terms of this body (no noise:
    MuscleMimic adds none) and the four muscle states; the critic also sees the tracked bodies."""

    def terms(privileged: bool) -> dict[str, ObservationTermCfg]:
        out = {
            "command": ObservationTermCfg(func=mdp.generated_commands, params=dict(_CMD)),
            "motion_anchor_pos_b": ObservationTermCfg(func=tmdp.motion_anchor_pos_b, params=dict(_CMD)),
            "motion_anchor_ori_b": ObservationTermCfg(func=tmdp.motion_anchor_ori_b, params=dict(_CMD)),
        }
        if privileged:
            out["body_pos"] = ObservationTermCfg(func=tmdp.robot_body_pos_b, params=dict(_CMD))
            out["body_ori"] = ObservationTermCfg(func=tmdp.robot_body_ori_b, params=dict(_CMD))
        out |= {
            "base_lin_vel": ObservationTermCfg(func=mdp.base_lin_vel),
            "base_ang_vel": ObservationTermCfg(func=mdp.base_ang_vel),
            "joint_pos": ObservationTermCfg(func=mdp.joint_pos_rel),
            "joint_vel": ObservationTermCfg(func=mdp.joint_vel_rel),
            "actions": ObservationTermCfg(func=mdp.last_action),
        }
        return out | muscle_observations()

    return {
        "policy": ObservationGroupCfg(terms=terms(privileged=False)),
        "critic": ObservationGroupCfg(terms=terms(privileged=True)),
    }


def _check_dims(variant: mf.Variant) -> EventTermCfg:
    return EventTermCfg(func=check_observation_dims, mode="reset", params={"expected": observation_dims(variant)})


@dataclass(kw_only=True)
class MyoFullBodyTrackingEnvCfg(ManagerBasedRlEnvCfg):
    """The ``locked_fingers`` variant (354 muscles, the report's); :func:`myofullbody_tracking_cfg` builds either."""

    motion_file: str | list[str] | None = None
    """MyoFullBody motion clip(s) (NPZ); None: the embedded G1 walk retargeted (made and cached on first use)."""
    scene: SceneCfg = field(default_factory=lambda: SceneCfg(num_envs=8192, entities={"robot": mf.entity_cfg()}))
    """8192 worlds of the body (the report's); its variant's entity config."""
    sim: SimulationCfg = field(
        default_factory=lambda: SimulationCfg(timestep=TIMESTEP, iterations=4, ls_iterations=8, nconmax=96, njmax=768)
    )
    """MuscleMimic's MJX solver: dt 2 ms, Newton 4 iterations / 8 line-search, 96 contacts, 768 rows."""
    decimation: int = DECIMATION
    """5 substeps a policy step: 100 Hz."""
    episode_length_s: float = 10.0
    """1000 policy steps: the report's truncation."""
    commands: dict[str, CommandTermCfg | None] = field(
        default_factory=lambda: {
            COMMAND: mmdp.MyoMotionCommandCfg(
                anchor_body_name=mf.ANCHOR_BODY_NAME, body_names=mf.TRACKED_BODY_NAMES,
                joint_position_range=(-0.05, 0.05), velocity_range={},
            )
        }
    )
    """The motion command: half the G1's joint noise, no velocity noise."""
    observations: dict[str, ObservationGroupCfg | None] = field(default_factory=tracking_observations)
    """Tracking observations plus muscle activation, length, velocity and force (actor and critic)."""
    actions: dict = field(default_factory=lambda: {"muscles": mmdp.MuscleExcitationActionCfg()})
    """One excitation per muscle, in [0, 1]."""
    rewards: dict[str, RewardTermCfg | None] = field(
        default_factory=lambda: {
            # MuscleMimic's MimicReward (conf_fullbody.yaml): weight, then std = 1 / sqrt(its exponent)
            "motion_body_pos": _tracking(tmdp.motion_body_pos_exp, weight=0.6, std=0.1),  # rpos, exp 100
            "motion_body_ori": _tracking(tmdp.motion_body_ori_exp, weight=0.01, std=0.316),  # rquat, exp 10
            "motion_body_lin_vel": _tracking(tmdp.motion_body_lin_vel_exp, weight=0.1, std=3.16),  # rvel, exp 0.1
            "motion_body_ang_vel": _tracking(tmdp.motion_body_ang_vel_exp, weight=0.1, std=3.16),
            "motion_global_anchor_pos": _tracking(tmdp.motion_anchor_pos_exp, weight=0.1, std=0.316),  # root_pos
            "motion_anchor_vel": _tracking(mmdp.motion_anchor_vel_exp, weight=0.1, std=0.316),  # root_vel, exp 10
            "motion_joint_pos": _tracking(mmdp.motion_joint_pos_exp, weight=0.1, std=0.316),  # qpos, exp 10
            "motion_joint_vel": _tracking(mmdp.motion_joint_vel_exp, weight=0.1, std=0.707),  # qvel, exp 2
            "muscle_activation": RewardTermCfg(func=mmdp.muscle_activation_l2, weight=_per_step(-0.1)),
        }
    )
    """MuscleMimic's tracking kernels (per-step weights over dt) and an activation penalty."""
    terminations: dict[str, TerminationTermCfg | None] = field(
        default_factory=lambda: {
            "time_out": TerminationTermCfg(func=mdp.time_out, time_out=True),
            "anchor_pos": TerminationTermCfg(func=tmdp.bad_anchor_height, params={**_CMD, "threshold": 0.25}),
            "anchor_ori": TerminationTermCfg(func=tmdp.bad_anchor_ori, params={**_CMD, "threshold": 0.8}),
            "ee_body_pos": TerminationTermCfg(
                func=tmdp.bad_body_height,
                params={**_CMD, "threshold": 0.25, "body_names": mf.END_EFFECTOR_BODY_NAMES},
            ),
        }
    )
    """The G1 task's: anchor height and tilt, ankle / wrist height, the time limit."""
    events: dict[str, EventTermCfg | None] = field(
        default_factory=lambda: {"check_observation_dims": _check_dims("locked_fingers")}
    )
    """Stops the first reset if the observation widths differ from the documented ones."""


def myofullbody_tracking_cfg(variant: mf.Variant = "locked_fingers") -> MyoFullBodyTrackingEnvCfg:
    """The task for one MyoFullBody variant: ``locked_fingers`` (354 muscles) or ``full`` (416)."""
    cfg = MyoFullBodyTrackingEnvCfg()
    cfg.scene.entities["robot"] = mf.entity_cfg(variant)
    cfg.events["check_observation_dims"] = _check_dims(variant)
    return cfg


def full_variant_cfg() -> MyoFullBodyTrackingEnvCfg:
    """The 416-muscle MyoFullBody, fingers moving."""
    return myofullbody_tracking_cfg("full")
