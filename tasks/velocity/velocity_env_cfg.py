"""G1 velocity-command locomotion (Isaac Lab's ``G1RoughEnvCfg`` / mjlab's G1 velocity task as the model).

Observations: ``policy`` = base linear (pelvis IMU) and angular velocity, projected gravity, the velocity command,
joint positions and velocities, the last action (noisy), read by the actor and the critic (Isaac Lab's velocity
task has one group too). The rough task adds a 1.6 m x 1.0 m height scan at 0.1 m. Reward weights follow Isaac Lab's G1 rough config (``G1Rewards``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnvCfg
from locomimic.managers import (
    CommandTermCfg,
    CurriculumTermCfg,
    EventTermCfg,
    JointPositionActionCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
    UniformNoiseCfg,
)
from locomimic.mdp.velocity_command import UniformVelocityCommandCfg, VelocityRangesCfg
from locomimic.robots.unitree_g1 import ACTION_SCALE, FOOT_SITE_NAMES, G1_SOLE_PRIORITY_CFG, SOLE_COLLISION_PATTERN
from locomimic.scene import SceneCfg, SceneEntityCfg, TerrainCfg
from locomimic.sim import SimulationCfg
from locomimic.terrains import (
    BoxesTerrainCfg,
    PyramidSlopeTerrainCfg,
    PyramidStairsTerrainCfg,
    RandomUniformTerrainCfg,
    TerrainGeneratorCfg,
)

COMMAND = "base_velocity"
_CMD = {"command_name": COMMAND}
SCAN = {"size": (1.6, 1.0), "resolution": 0.1, "offset": 0.0}
"""Isaac Lab's height scanner grid (17 x 11 rays)."""


def rough_terrain_cfg() -> TerrainGeneratorCfg:
    """Isaac Lab's ``ROUGH_TERRAINS_CFG`` proportions: stairs up / down 0.2 each, boxes 0.2, roughness 0.2,
    slopes up / down 0.1 each; 10 levels x 20 columns of 8 m tiles."""
    return TerrainGeneratorCfg(
        num_rows=10,
        num_cols=20,
        max_init_level=5,
        sub_terrains={
            "stairs": PyramidStairsTerrainCfg(proportion=0.2),
            "stairs_down": PyramidStairsTerrainCfg(proportion=0.2, inverted=True),
            "boxes": BoxesTerrainCfg(proportion=0.2),
            "rough": RandomUniformTerrainCfg(proportion=0.2),
            "slope": PyramidSlopeTerrainCfg(proportion=0.1),
            "slope_down": PyramidSlopeTerrainCfg(proportion=0.1, inverted=True),
        },
    )


def _noise(x: float) -> UniformNoiseCfg:
    return UniformNoiseCfg(n_min=-x, n_max=x)


def velocity_observations(height_scan: bool) -> dict[str, ObservationGroupCfg]:
    def terms(noisy: bool) -> dict[str, ObservationTermCfg | None]:
        n = _noise if noisy else (lambda x: None)
        out = {
            "base_lin_vel": ObservationTermCfg(func=mdp.imu_lin_vel, params={"site_name": "imu_in_pelvis"}, noise=n(0.1)),
            "base_ang_vel": ObservationTermCfg(func=mdp.base_ang_vel, noise=n(0.2)),
            "projected_gravity": ObservationTermCfg(func=mdp.projected_gravity, noise=n(0.05)),
            "command": ObservationTermCfg(func=mdp.generated_commands, params=dict(_CMD)),
            "joint_pos": ObservationTermCfg(func=mdp.joint_pos_rel, noise=n(0.01)),
            "joint_vel": ObservationTermCfg(func=mdp.joint_vel_rel, noise=n(1.5)),
            "actions": ObservationTermCfg(func=mdp.last_action),
        }
        if height_scan:
            out["height_scan"] = ObservationTermCfg(func=mdp.height_scan, params=dict(SCAN), noise=n(0.1), clip=(-1.0, 1.0))
        return out

    # one group, which the critic reads too (Isaac Lab's velocity task): the height scan is the costly term (every
    # ray tests every terrain geom), so it is cast once a step
    return {"policy": ObservationGroupCfg(terms=terms(noisy=True), enable_corruption=True)}


UNDESIRED_CONTACT_BODIES = (r".*_hip_.*_link", r".*_knee_link")
_HIPS = SceneEntityCfg("robot", joint_names=(r".*_hip_yaw_joint", r".*_hip_roll_joint"))
_ARMS = SceneEntityCfg("robot", joint_names=(r".*_shoulder_.*", r".*_elbow_joint", r".*_wrist_.*"))
_WAIST = SceneEntityCfg("robot", joint_names=(r"waist_.*",))
_ANKLES = SceneEntityCfg("robot", joint_names=(r".*_ankle_pitch_joint", r".*_ankle_roll_joint"))
_LEGS = SceneEntityCfg("robot", joint_names=(r".*_hip_.*", r".*_knee_joint", r".*_ankle_.*"))
_HIPS_KNEES = SceneEntityCfg("robot", joint_names=(r".*_hip_.*", r".*_knee_joint"))
MIN_BASE_HEIGHT = 0.3
"""[m] over the terrain under the base: a fall (the G1's pelvis stands at 0.76 m; the highest step of the rough grid
is 0.23 m), ours: neither Isaac Lab's nor mjlab's G1 task ends on the base height."""


@dataclass(kw_only=True)
class VelocityFlatEnvCfg(ManagerBasedRlEnvCfg):
    scene: SceneCfg = field(default_factory=lambda: SceneCfg(num_envs=4096, entities={"robot": G1_SOLE_PRIORITY_CFG}))
    """4096 worlds of the G1 (sole contact priority) on the plane."""
    sim: SimulationCfg = field(
        default_factory=lambda: SimulationCfg(timestep=0.005, iterations=10, ls_iterations=20, nconmax=35, njmax=250)
    )
    """Physics as the G1 tracking task (dt 0.005, 10 / 20 solver iterations)."""
    decimation: int = 4
    """A 50 Hz policy."""
    episode_length_s: float = 20.0
    """1000 env steps (Isaac Lab's 20 s)."""
    commands: dict[str, CommandTermCfg | None] = field(
        default_factory=lambda: {
            COMMAND: UniformVelocityCommandCfg(
                resampling_time_range=(10.0, 10.0),
                rel_standing_envs=0.02,
                heading_command=True,
                heading_control_stiffness=0.5,
                ranges=VelocityRangesCfg(lin_vel_x=(0.0, 1.0), lin_vel_y=(0.0, 0.0), ang_vel_z=(-1.0, 1.0)),
            )
        }
    )
    """Isaac Lab's G1 ranges: forward 0-1 m/s, no sideways, yaw rate +-1 rad/s steered to a heading; 2 % stand."""
    observations: dict[str, ObservationGroupCfg | None] = field(default_factory=lambda: velocity_observations(False))
    """``policy`` (noisy), the actor's and the critic's."""
    actions: dict = field(
        default_factory=lambda: {"joint_pos": JointPositionActionCfg(joint_names=(".*",), scale=dict(ACTION_SCALE))}
    )
    """One joint position target per joint: ``default_joint_pos + ACTION_SCALE x action``."""
    rewards: dict[str, RewardTermCfg | None] = field(
        default_factory=lambda: {
            "track_lin_vel_xy_exp": RewardTermCfg(func=mdp.track_lin_vel_xy_exp, weight=1.0, params={**_CMD, "std": 0.5}),
            "track_ang_vel_z_exp": RewardTermCfg(func=mdp.track_ang_vel_z_exp, weight=2.0, params={**_CMD, "std": 0.5}),
            "termination_penalty": RewardTermCfg(func=mdp.is_terminated, weight=-200.0),
            "feet_air_time": RewardTermCfg(
                func=mdp.feet_air_time, weight=0.25, params={**_CMD, "site_names": FOOT_SITE_NAMES, "threshold": 0.4}
            ),
            "flat_orientation_l2": RewardTermCfg(func=mdp.flat_orientation_l2, weight=-1.0),
            "action_rate_l2": RewardTermCfg(func=mdp.action_rate_l2, weight=-0.005),
            "joint_limit": RewardTermCfg(func=mdp.joint_pos_limits, weight=-1.0, params={"entity_cfg": _ANKLES}),
            "posture_hips": RewardTermCfg(func=mdp.joint_deviation_l2, weight=-0.1, params={"entity_cfg": _HIPS}),
            "posture_arms": RewardTermCfg(func=mdp.joint_deviation_l2, weight=-0.1, params={"entity_cfg": _ARMS}),
            "posture_waist": RewardTermCfg(func=mdp.joint_deviation_l2, weight=-0.1, params={"entity_cfg": _WAIST}),
            "undesired_contacts": RewardTermCfg(
                func=mdp.undesired_contacts, weight=-1.0, params={"body_names": UNDESIRED_CONTACT_BODIES, "threshold": 1.0}
            ),
            "feet_slip": RewardTermCfg(
                func=mdp.feet_slip, weight=-0.1,
                params={**_CMD, "site_names": FOOT_SITE_NAMES, "command_threshold": 0.05},
            ),
            "joint_torques_l2": RewardTermCfg(func=mdp.joint_torques_l2, weight=-1.5e-7, params={"entity_cfg": _LEGS}),
            "joint_acc_l2": RewardTermCfg(func=mdp.joint_acc_l2, weight=-1.25e-7, params={"entity_cfg": _HIPS_KNEES}),
        }
    )
    """Isaac Lab's ``G1Rewards`` (its L1 joint deviations as L2 here), plus its base config's undesired-contact
    penalty (-1 per body touching with more than 1 N) on the hips, thighs and knees; mjlab's G1 ``foot_slip``
    (-0.1, squared sole-site speed in contact, while the command moves); Isaac Lab's G1 rough torque (-1.5e-7, hips,
    knees, ankles) and acceleration (-1.25e-7, hips and knees) penalties (mjlab's G1 task has neither)."""
    terminations: dict[str, TerminationTermCfg | None] = field(
        default_factory=lambda: {
            "time_out": TerminationTermCfg(func=mdp.time_out, time_out=True),
            "fell_over": TerminationTermCfg(func=mdp.bad_orientation, params={"limit_angle": math.radians(70.0)}),
            "base_contact": TerminationTermCfg(
                func=mdp.illegal_contact, params={"body_names": ("pelvis", "torso_link"), "threshold": 1.0}
            ),
            "base_too_low": TerminationTermCfg(
                func=mdp.root_terrain_height_below, params={"minimum_height": MIN_BASE_HEIGHT}
            ),
        }
    )
    """The time limit and a fall: the base tilted past 70 degrees (mjlab's ``fell_over``), the pelvis or torso
    touching anything with more than 1 N (Isaac Lab's ``base_contact``), or the base less than 0.3 m over the
    terrain under it (:data:`MIN_BASE_HEIGHT`)."""
    events: dict[str, EventTermCfg | None] = field(
        default_factory=lambda: {
            "reset_base": EventTermCfg(
                func=mdp.reset_root_state_on_terrain, mode="reset",
                params={"pose_range": {"x": (-0.5, 0.5), "y": (-0.5, 0.5), "yaw": (-math.pi, math.pi)}},
            ),
            "reset_joints": EventTermCfg(func=mdp.reset_joints_by_offset, mode="reset"),
            "push_robot": EventTermCfg(
                func=mdp.push_by_setting_velocity, mode="interval", interval_range_s=(10.0, 15.0),
                params={"velocity_range": {"x": (-0.5, 0.5), "y": (-0.5, 0.5)}},
            ),
            "foot_friction": EventTermCfg(
                func=mdp.randomize_field, mode="startup",
                params={"field": "geom_friction", "names": (SOLE_COLLISION_PATTERN,), "operation": "abs",
                        "columns": (0,), "ranges": (0.3, 1.2), "shared": True},
            ),
        }
    )
    """Reset on the world's origin (random yaw), pushes every 10-15 s, sole friction 0.3-1.2."""


@dataclass(kw_only=True)
class VelocityRoughEnvCfg(VelocityFlatEnvCfg):
    scene: SceneCfg = field(
        default_factory=lambda: SceneCfg(
            num_envs=4096, entities={"robot": G1_SOLE_PRIORITY_CFG}, terrain=TerrainCfg(generator=rough_terrain_cfg())
        )
    )
    """4096 worlds on the generated rough terrain."""
    sim: SimulationCfg = field(
        default_factory=lambda: SimulationCfg(timestep=0.005, iterations=10, ls_iterations=20, nconmax=60, njmax=400)
    )
    """As the flat task, with room for the more contacts of steps and bumps."""
    observations: dict[str, ObservationGroupCfg | None] = field(default_factory=lambda: velocity_observations(True))
    """The flat task's groups plus the height scan."""
    curriculum: dict[str, CurriculumTermCfg | None] = field(
        default_factory=lambda: {"terrain_levels": CurriculumTermCfg(func=mdp.terrain_levels_vel, params=dict(_CMD))}
    )
    """Up a level past half a tile, down under half the commanded distance."""


def _play(cfg: VelocityFlatEnvCfg) -> VelocityFlatEnvCfg:
    cfg.scene.num_envs = 16
    cfg.observations["policy"].enable_corruption = False
    cfg.events["push_robot"] = None
    return cfg


def velocity_flat_play_cfg() -> VelocityFlatEnvCfg:
    return _play(VelocityFlatEnvCfg())


def velocity_rough_play_cfg() -> VelocityRoughEnvCfg:
    """16 worlds spread over every level of a smaller (5 x 5) grid, no curriculum."""
    cfg = _play(VelocityRoughEnvCfg())
    gen = cfg.scene.terrain.generator
    gen.num_rows, gen.num_cols, gen.max_init_level = 5, 5, 4
    cfg.curriculum = {}
    return cfg
