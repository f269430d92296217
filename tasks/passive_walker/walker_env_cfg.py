"""The ``PassiveWalker`` task: walk down the virtual slope as far as possible in 10 s without falling.

* Physics at 1 ms (the model's timestep), control at 100 Hz (decimation 10): the expert walks as
  well as at 200 Hz (19.8 m in 10 s, no fall in 64 worlds either way), and on a CPU, where warp's
  per-launch cost makes physics dominate, a simulated second costs about the same while the
  policy is queried half as often and PPO's 128-step rollouts span 1.28 s (2.5 gait steps).
* Observation ``policy``: the robot's 11-D layout with slot 0 (``slide_x``) zeroed (see
  :func:`~locomimic.tasks.passive_walker.mdp.walker_obs`); ``expert``: the FSM's targets for the same
  state, for demonstrations and the imitation loss (the policy never sees it).
* Actions: the three joint targets in ``ACTION_JOINT_NAMES`` order (hip [rad], left_knee, right_knee
  [m]), scale 1 and no offset, so the action IS the PD target, clipped to ``ACTION_LIMITS``. One
  action term per joint: the term order fixes the action order whatever the actuator order
  (the actuators follow the joint order left_knee, hip, right_knee), and each gets its own clip.
* Reward: forward progress of the step, ``x_t+1 - x_t`` [m] (times ``rewards.progress.weight``,
  the reward scale).
* Terminations: torso centre below 0.5 m or |torso pitch| > 0.8 rad; time-out after 10 s.
* Reset: the initial state with the 0.75 m/s launch push, plus small noise on speed, hip angle
  and pitch rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnvCfg
from locomimic.managers import (
    EventTermCfg,
    JointPositionActionCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from locomimic.robots.passive_walker import (
    ACTION_JOINT_NAMES,
    ACTION_LIMITS,
    WALKER_ENTITY_CFG,
    WALKER_GRAVITY,
    WALKER_TIMESTEP,
)
from locomimic.scene import SceneCfg, SceneEntityCfg
from locomimic.sim import SimulationCfg
from locomimic.tasks.passive_walker import mdp as walker_mdp
from locomimic.tasks.passive_walker.expert import FALL_HEIGHT, FALL_PITCH

CONTROL_DECIMATION = 10
"""Physics steps per env step: 10 x 1 ms = 100 Hz."""


def _actions() -> dict:
    return {
        name: JointPositionActionCfg(joint_names=(name,), scale=1.0, use_default_offset=False, clip=(-lim, lim))
        for name, lim in zip(ACTION_JOINT_NAMES, ACTION_LIMITS)
    }


@dataclass(kw_only=True)
class PassiveWalkerEnvCfg(ManagerBasedRlEnvCfg):
    scene: SceneCfg = field(default_factory=lambda: SceneCfg(num_envs=64, entities={"robot": WALKER_ENTITY_CFG}))
    """64 walkers on the plane."""
    sim: SimulationCfg = field(
        default_factory=lambda: SimulationCfg(timestep=WALKER_TIMESTEP, gravity=WALKER_GRAVITY)
    )
    """The model's 1 ms timestep and the virtual slope's rotated gravity."""
    decimation: int = CONTROL_DECIMATION
    """A 100 Hz policy (``CONTROL_DECIMATION``)."""
    episode_length_s: float = 10.0
    """1000 env steps."""
    observations: dict = field(
        default_factory=lambda: {
            "policy": ObservationGroupCfg(terms={"walker": ObservationTermCfg(func=walker_mdp.walker_obs)}),
            "expert": ObservationGroupCfg(terms={"targets": ObservationTermCfg(func=walker_mdp.ExpertTargets)}),
        }
    )
    """``policy``: the robot's 11-D layout; ``expert``: the FSM's targets (never the policy's input)."""
    actions: dict = field(default_factory=_actions)
    """The three PD targets (hip, left and right knee), one term each, clipped to ``ACTION_LIMITS``."""
    rewards: dict = field(
        default_factory=lambda: {"progress": RewardTermCfg(func=walker_mdp.ForwardProgress, weight=1.0)}
    )
    """Forward progress of the step [m]."""
    terminations: dict = field(
        default_factory=lambda: {
            "time_out": TerminationTermCfg(func=mdp.time_out, time_out=True),
            "torso_low": TerminationTermCfg(func=mdp.root_height_below, params={"minimum_height": FALL_HEIGHT}),
            "torso_pitch": TerminationTermCfg(
                func=mdp.joint_pos_out_of_bounds,
                params={"bounds": (-FALL_PITCH, FALL_PITCH), "entity_cfg": SceneEntityCfg("robot", joint_names=("torso_pitch",))},
            ),
        }
    )
    """The time limit, a fallen torso (height or pitch)."""
    events: dict = field(
        default_factory=lambda: {
            "reset_walker": EventTermCfg(
                func=walker_mdp.reset_walker,
                mode="reset",
                params={"speed_range": (-0.1, 0.1), "hip_range": (-0.03, 0.03), "pitch_rate_range": (-0.1, 0.1)},
            )
        }
    )
    """Reset: the initial state with its launch push, plus small noise."""


def walker_ppo_cfg() -> dict:
    """Overrides of PPO's defaults (``agents/ppo/config.yaml``): the write-up's PPO (gamma 0.99, lambda 0.95, clip 0.2,
    entropy 0.01, lr 1e-3, 128-step rollouts; rsl-rl's KL-adaptive step size) with a small actor the
    BC policy loads into."""
    return {
        "num_steps_per_env": 128,
        "save_interval": 25,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "actor": {"hidden_dims": [96, 96], "activation": "elu", "distribution_cfg": {"init_std": 0.1}},
        "critic": {"hidden_dims": [96, 96], "activation": "elu"},
        "algorithm": {
            "learning_rate": 1e-3, "schedule": "adaptive", "gamma": 0.99, "lam": 0.95, "clip_param": 0.2,
            "entropy_coef": 0.01, "num_learning_epochs": 5, "num_mini_batches": 4,
        },
    }
