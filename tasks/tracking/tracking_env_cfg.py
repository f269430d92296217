"""G1 whole-body motion tracking on flat ground (BeyondMimic as reimplemented by mjlab; LocoMimic report §2).

Observation groups (Table 5): ``policy`` 160 = command 58, anchor pose error 3 + 6, base velocities
3 + 3, joints 29 + 29, last action 29 (noisy); ``critic`` 286 = the same without noise plus the
tracked bodies' positions 14 x 3 and orientations 14 x 6 in the robot's anchor frame. Rewards
(Table 6) and their weights are in :attr:`TrackingEnvCfg.rewards`; the env scales every term by the
step dt, so a perfect 10 s episode returns ``(0.5 + 0.5 + 4 x 1.0) x 10 = 50``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import torch

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnvCfg
from locomimic.managers import (
    CommandTermCfg,
    EventTermCfg,
    JointPositionActionCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
    UniformNoiseCfg,
)
from locomimic.robots.unitree_g1 import (
    ACTION_SCALE, G1_ENTITY_CFG, G1_SOLE_PRIORITY_CFG, SOLE_COLLISION_PATTERN, g1_spec,
)
from locomimic.scene import EntityCfg, InitialStateCfg, SceneCfg
from locomimic.sim import SimulationCfg
from locomimic.tasks.tracking import mdp as tmdp
from locomimic.tasks.tracking.mdp.commands import motion_dataset
from locomimic.utils.gl import GHOST_RGBA

COMMAND = "motion"
END_EFFECTOR_BODY_NAMES = (
    "left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link",
)
PUSH_VELOCITY_RANGE = {
    "x": (-0.5, 0.5), "y": (-0.5, 0.5), "z": (-0.2, 0.2),
    "roll": (-0.52, 0.52), "pitch": (-0.52, 0.52), "yaw": (-0.78, 0.78),
}

_CMD = {"command_name": COMMAND}


def _noise(x: float) -> UniformNoiseCfg:
    return UniformNoiseCfg(n_min=-x, n_max=x)


def _tracking(func, weight: float, std: float) -> RewardTermCfg:
    """A Gaussian tracking kernel ``exp(-err / std**2)`` of the motion command."""
    return RewardTermCfg(func=func, weight=weight, params={**_CMD, "std": std})


def tracking_observations(state_estimation: bool = True) -> dict[str, ObservationGroupCfg]:
    """The actor (``policy``) and critic groups; without state estimation the actor lacks the
    anchor position error and the base linear velocity (quantities a real robot cannot measure)."""

    def terms(noisy: bool, privileged: bool) -> dict[str, ObservationTermCfg | None]:
        n = _noise if noisy else (lambda x: None)
        out: dict[str, ObservationTermCfg | None] = {
            "command": ObservationTermCfg(func=mdp.generated_commands, params=dict(_CMD)),
            "motion_anchor_pos_b": ObservationTermCfg(func=tmdp.motion_anchor_pos_b, params=dict(_CMD), noise=n(0.25)),
            "motion_anchor_ori_b": ObservationTermCfg(func=tmdp.motion_anchor_ori_b, params=dict(_CMD), noise=n(0.05)),
        }
        if privileged:
            out["body_pos"] = ObservationTermCfg(func=tmdp.robot_body_pos_b, params=dict(_CMD))
            out["body_ori"] = ObservationTermCfg(func=tmdp.robot_body_ori_b, params=dict(_CMD))
        out |= {
            # the pelvis IMU's velocimeter, not the pelvis origin (they differ by omega x r)
            "base_lin_vel": ObservationTermCfg(
                func=mdp.imu_lin_vel, params={"site_name": "imu_in_pelvis"}, noise=n(0.5)
            ),
            "base_ang_vel": ObservationTermCfg(func=mdp.base_ang_vel, noise=n(0.2)),
            # the actor reads the biased encoders, the critic the true joint positions
            "joint_pos": ObservationTermCfg(func=mdp.joint_pos_rel, params={"biased": not privileged}, noise=n(0.01)),
            "joint_vel": ObservationTermCfg(func=mdp.joint_vel_rel, noise=n(0.5)),
            "actions": ObservationTermCfg(func=mdp.last_action),
        }
        return out

    policy = terms(noisy=True, privileged=False)
    if not state_estimation:
        policy["motion_anchor_pos_b"] = None
        policy["base_lin_vel"] = None
    return {
        "policy": ObservationGroupCfg(terms=policy, enable_corruption=True),
        "critic": ObservationGroupCfg(terms=terms(noisy=False, privileged=True)),
    }


class check_observation_dims:
    """Event (``reset``): on the first reset, fail unless the observation groups have ``expected`` widths.

    The observation manager is built after the events, so the check waits for the first reset,
    which every caller (``env.reset()``, the rsl-rl adapter) does right after construction.
    """

    def __init__(self, cfg, env):
        self._checked = False

    def __call__(self, env, env_mask: torch.Tensor, expected: dict[str, int]) -> None:
        if self._checked:
            return
        got = env.observation_manager.group_dims
        wrong = {g: (got.get(g), d) for g, d in expected.items() if got.get(g) != d}
        if wrong:
            detail = "; ".join(
                f"group {g!r} has {have} dims, expected {want} ({env.observation_manager.term_dims.get(g)})"
                for g, (have, want) in wrong.items()
            )
            raise ValueError(f"{type(env.cfg).__name__}: observation widths do not add up: {detail}")
        self._checked = True


@dataclass(kw_only=True)
class TrackingEnvCfg(ManagerBasedRlEnvCfg):
    motion_file: str | list[str] | None = None
    """Motion clip(s) to track: NPZ files, folders, globs or manifests (:mod:`locomimic.motions.dataset`); None:
    the embedded synthesized walk (made and cached on first use)."""
    scene: SceneCfg = field(default_factory=lambda: SceneCfg(num_envs=4096, entities={"robot": G1_SOLE_PRIORITY_CFG}))
    """4096 worlds of the G1 with sole contact priority, on the plane."""
    sim: SimulationCfg = field(
        default_factory=lambda: SimulationCfg(timestep=0.005, iterations=10, ls_iterations=20, nconmax=35, njmax=250)
    )
    """Physics as mjlab's G1 tracking task (dt 0.005, 10 / 20 solver iterations, 35 contacts, 250 rows),
    so the two frameworks are benchmarked on the same work."""
    decimation: int = 4
    """A 50 Hz policy (step dt 0.02 s)."""
    episode_length_s: float = 10.0
    """500 env steps; a clip that ends sooner restarts (``restart_at_motion_end``)."""
    commands: dict[str, CommandTermCfg | None] = field(default_factory=lambda: {COMMAND: tmdp.MotionCommandCfg()})
    """The motion reference (``motion``), the source of every tracking term."""
    observations: dict[str, ObservationGroupCfg | None] = field(default_factory=tracking_observations)
    """``policy`` (160 dims, noisy) and ``critic`` (286 dims, privileged): docs/tracking.md."""
    actions: dict = field(
        default_factory=lambda: {"joint_pos": JointPositionActionCfg(joint_names=(".*",), scale=dict(ACTION_SCALE))}
    )
    """One joint position target per joint: ``default_joint_pos + ACTION_SCALE x action``."""
    rewards: dict[str, RewardTermCfg | None] = field(
        default_factory=lambda: {
            "motion_global_anchor_pos": _tracking(tmdp.motion_anchor_pos_exp, weight=0.5, std=0.3),
            "motion_global_anchor_ori": _tracking(tmdp.motion_anchor_ori_exp, weight=0.5, std=0.4),
            "motion_body_pos": _tracking(tmdp.motion_body_pos_exp, weight=1.0, std=0.3),
            "motion_body_ori": _tracking(tmdp.motion_body_ori_exp, weight=1.0, std=0.4),
            "motion_body_lin_vel": _tracking(tmdp.motion_body_lin_vel_exp, weight=1.0, std=1.0),
            "motion_body_ang_vel": _tracking(tmdp.motion_body_ang_vel_exp, weight=1.0, std=3.14),
            "action_rate_l2": RewardTermCfg(func=mdp.action_rate_l2, weight=-0.1),
            "joint_limit": RewardTermCfg(func=mdp.joint_pos_limits, weight=-10.0),
            "self_contacts": RewardTermCfg(func=tmdp.self_contacts, weight=-0.1, params={"force_threshold": 10.0}),
        }
    )
    """The report's Table 6: six tracking kernels and three penalties."""
    terminations: dict[str, TerminationTermCfg | None] = field(
        default_factory=lambda: {
            "time_out": TerminationTermCfg(func=mdp.time_out, time_out=True),
            "anchor_pos": TerminationTermCfg(func=tmdp.bad_anchor_height, params={**_CMD, "threshold": 0.25}),
            "anchor_ori": TerminationTermCfg(func=tmdp.bad_anchor_ori, params={**_CMD, "threshold": 0.8}),
            "ee_body_pos": TerminationTermCfg(
                func=tmdp.bad_body_height, params={**_CMD, "threshold": 0.25, "body_names": END_EFFECTOR_BODY_NAMES}
            ),
        }
    )
    """The time limit and the anchor / end-effector deviations from the reference."""
    events: dict[str, EventTermCfg | None] = field(
        default_factory=lambda: {
            "push_robot": EventTermCfg(
                func=mdp.push_by_setting_velocity, mode="interval", interval_range_s=(1.0, 3.0),
                params={"velocity_range": dict(PUSH_VELOCITY_RANGE)},
            ),
            "foot_friction": EventTermCfg(
                func=mdp.randomize_field, mode="startup",
                params={"field": "geom_friction", "names": (SOLE_COLLISION_PATTERN,), "operation": "abs",
                        "columns": (0,), "ranges": (0.3, 1.2), "shared": True},
            ),
            "torso_com": EventTermCfg(
                func=mdp.randomize_field, mode="startup",
                params={"field": "body_ipos", "names": ("torso_link",), "operation": "add",
                        "ranges": ((-0.025, 0.025), (-0.05, 0.05), (-0.05, 0.05))},
            ),
            "encoder_bias": EventTermCfg(
                func=tmdp.randomize_encoder_bias, mode="startup", params={"position_range": (-0.01, 0.01)}
            ),
            "check_observation_dims": EventTermCfg(
                func=check_observation_dims, mode="reset", params={"expected": {"policy": 160, "critic": 286}}
            ),
        }
    )
    """Pushes, sole friction and torso CoM randomization, encoder bias, the observation width check."""

    def check(self) -> None:
        """Every motion command's dataset (its own ``motion_file`` or this one) names clips that exist, before the
        env is built: a typo in a manifest costs a second, not the simulator's start (frame ranges are checked when
        the clips are read)."""
        for term in self.commands.values():
            if isinstance(term, tmdp.MotionCommandCfg):
                motion_dataset(term, self.motion_file, default_walk=False)


def tracking_no_state_estimation_cfg() -> TrackingEnvCfg:
    """The actor without the anchor position error and base linear velocity (154 dims)."""
    cfg = TrackingEnvCfg(observations=tracking_observations(state_estimation=False))
    cfg.events["check_observation_dims"].params["expected"] = {"policy": 154, "critic": 286}
    return cfg


# ---------------------------------------------------------------------- play: the reference as a ghost


def ghost_spec() -> mujoco.MjSpec:
    """The G1 as a see-through, non-colliding, weightless ghost (no actuators) for showing the reference."""
    spec = g1_spec(with_actuators=False)
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
        geom.material = ""
        geom.rgba = GHOST_RGBA if geom.group != 3 else (0.0, 0.0, 0.0, 0.0)
    for body in spec.bodies:
        body.gravcomp = 1.0
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    return spec


def tracking_play_cfg() -> TrackingEnvCfg:
    """Few worlds from the clip's start, no noise, no pushes, and the reference drawn as a ghost.

    The ghost is a second G1 entity with collisions off and gravity compensation; an event writes its
    root pose and joints from the reference after every env step (so physics never moves it for long).
    The actor's observations and the robot's model are the training task's, so its policies play here.
    """
    cfg = TrackingEnvCfg()
    cfg.scene.num_envs = 4
    cfg.scene.entities["ghost"] = EntityCfg(
        spec_fn=ghost_spec, init_state=InitialStateCfg(pos=G1_ENTITY_CFG.init_state.pos)
    )
    cfg.observations["policy"].enable_corruption = False
    cfg.events["push_robot"] = None
    cfg.events["ghost"] = EventTermCfg(
        func=tmdp.write_ghost_state, mode="interval", interval_range_s=(0.0, 0.0), params={"command_name": COMMAND}
    )
    cfg.commands[COMMAND].sampling_mode = "start"
    return cfg
