"""The cart-pole task: the cart's PD position target is the action; keep the pole upright."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import torch

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnvCfg
from locomimic.managers import (
    EventTermCfg,
    GaussianNoiseCfg,
    JointPositionActionCfg,
    ObservationGroupCfg,
    ObservationTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from locomimic.scene import ActuatorCfg, EntityCfg, SceneCfg, SceneEntityCfg
from locomimic.sim import SimulationCfg

# The floor and the rail are for the eye only (no collisions): in a video of the camera that follows the
# cart, the checkered floor shows it move and the rail with its posts where it is on the track.
CARTPOLE_XML = """
<mujoco model="cartpole">
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" width="256" height="256" rgb1="0.55 0.65 0.8" rgb2="0.1 0.15 0.2"/>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.25 0.3 0.35" rgb2="0.4 0.45 0.5"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="6 3 0.05" material="grid" contype="0" conaffinity="0"/>
    <geom name="rail" type="box" pos="0 0 0.5" size="3.2 0.02 0.02" rgba="0.7 0.7 0.7 1" contype="0" conaffinity="0"/>
    <geom name="post_left" type="cylinder" fromto="-3.2 0 0 -3.2 0 0.5" size="0.03" rgba="0.5 0.5 0.5 1"
          contype="0" conaffinity="0"/>
    <geom name="post_right" type="cylinder" fromto="3.2 0 0 3.2 0 0.5" size="0.03" rgba="0.5 0.5 0.5 1"
          contype="0" conaffinity="0"/>
    <body name="cart" pos="0 0 0.5">
      <joint name="slider" type="slide" axis="1 0 0" range="-3 3" limited="true" damping="0.1"/>
      <geom name="cart" type="box" size="0.2 0.15 0.1" mass="1" rgba="0.8 0.45 0.1 1" contype="0" conaffinity="0"/>
      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0.01"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0 0 0.8" size="0.03" mass="0.2" rgba="0.2 0.5 0.8 1"
              contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

CARTPOLE = EntityCfg(
    spec_fn=lambda: mujoco.MjSpec.from_string(CARTPOLE_XML),
    actuators=(ActuatorCfg(joint_names_expr=("slider",), stiffness=60.0, damping=8.0, effort_limit=60.0),),
)
_POLE = SceneEntityCfg("robot", joint_names=("hinge",))
_CART = SceneEntityCfg("robot", joint_names=("slider",))


def pole_upright(env, entity_cfg: SceneEntityCfg = _POLE) -> torch.Tensor:
    return torch.cos(env.scene[entity_cfg.name].data.joint_pos[:, entity_cfg.joint_ids]).squeeze(-1)


def pole_angle_abs(env, entity_cfg: SceneEntityCfg = _POLE) -> torch.Tensor:
    return env.scene[entity_cfg.name].data.joint_pos[:, entity_cfg.joint_ids].abs().squeeze(-1)


@dataclass(kw_only=True)
class CartpoleEnvCfg(ManagerBasedRlEnvCfg):
    scene: SceneCfg = field(default_factory=lambda: SceneCfg(num_envs=64, entities={"robot": CARTPOLE}, terrain=None))
    """64 worlds of the cart-pole, no ground."""
    sim: SimulationCfg = field(default_factory=lambda: SimulationCfg(timestep=0.01, iterations=1, ls_iterations=1))
    """10 ms physics with one solver iteration (nothing collides)."""
    decimation: int = 2
    """A 50 Hz policy."""
    episode_length_s: float = 5.0
    """250 env steps."""
    observations: dict = field(
        default_factory=lambda: {
            "policy": ObservationGroupCfg(
                terms={
                    "joint_pos": ObservationTermCfg(func=mdp.joint_pos_rel, noise=GaussianNoiseCfg(std=0.01)),
                    "joint_vel": ObservationTermCfg(func=mdp.joint_vel_rel, noise=GaussianNoiseCfg(std=0.01)),
                },
                enable_corruption=True,
            )
        }
    )
    """``policy``: the slider and hinge positions and velocities, with small noise."""
    actions: dict = field(default_factory=lambda: {"cart": JointPositionActionCfg(joint_names=("slider",), scale=1.0)})
    """The cart's position target [m]."""
    rewards: dict = field(
        default_factory=lambda: {
            "alive": RewardTermCfg(func=mdp.is_alive, weight=1.0),
            "upright": RewardTermCfg(func=pole_upright, weight=1.0),
            "cart_vel": RewardTermCfg(func=mdp.joint_vel_l2, weight=-0.01, params={"entity_cfg": _CART}),
            "terminated": RewardTermCfg(func=mdp.is_terminated, weight=-2.0),
        }
    )
    """Alive and upright, a small cart-velocity penalty, a penalty on termination."""
    terminations: dict = field(
        default_factory=lambda: {
            "time_out": TerminationTermCfg(func=mdp.time_out, time_out=True),
            "pole_fell": TerminationTermCfg(
                func=mdp.joint_pos_out_of_bounds, params={"bounds": (-0.5, 0.5), "entity_cfg": _POLE}
            ),
            "cart_out": TerminationTermCfg(
                func=mdp.joint_pos_out_of_bounds, params={"bounds": (-2.5, 2.5), "entity_cfg": _CART}
            ),
        }
    )
    """The time limit, the pole past 0.5 rad, the cart past 2.5 m."""
    events: dict = field(
        default_factory=lambda: {
            "reset_joints": EventTermCfg(
                func=mdp.reset_joints_by_offset,
                mode="reset",
                params={"position_range": (-0.1, 0.1), "velocity_range": (-0.1, 0.1)},
            )
        }
    )
    """Reset: the joints at small random offsets."""


def cartpole_ppo_cfg() -> dict:
    """Overrides of the generic PPO config (``agents/ppo/config.yaml``) for this task."""
    return {
        "num_steps_per_env": 32,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "actor": {"hidden_dims": [32, 32], "distribution_cfg": {"init_std": 0.5}},
        "critic": {"hidden_dims": [32, 32]},
        "algorithm": {"learning_rate": 1e-3, "entropy_coef": 0.0, "num_mini_batches": 2},
    }
