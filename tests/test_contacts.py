"""Body contact terms: a body resting on the ground counts, one in the air does not, worlds apart."""

from __future__ import annotations

import mujoco
import torch

from locomimic import mdp
from locomimic.envs import ManagerBasedRlEnv, ManagerBasedRlEnvCfg
from locomimic.managers import JointPositionActionCfg, ObservationGroupCfg, ObservationTermCfg, RewardTermCfg
from locomimic.scene import ActuatorCfg, EntityCfg, InitialStateCfg, SceneCfg

XML = """
<mujoco><worldbody>
  <body name="base" pos="0 0 0.5"><freejoint/>
    <geom type="box" size="0.2 0.2 0.1" mass="1"/>
    <body name="arm" pos="0 0 0.3"><joint name="hinge" axis="0 1 0" damping="1"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.01"/></body>
  </body>
</worldbody></mujoco>
"""


def test_a_resting_body_is_in_contact_a_raised_one_is_not():
    cfg = ManagerBasedRlEnvCfg(
        scene=SceneCfg(num_envs=2, entities={"robot": EntityCfg(
            spec_fn=lambda: mujoco.MjSpec.from_string(XML),
            init_state=InitialStateCfg(pos=(0.0, 0.0, 0.1)),
            actuators=(ActuatorCfg(joint_names_expr=("hinge",), stiffness=1.0, damping=0.1, effort_limit=1.0),),
        )}),
        observations={"policy": ObservationGroupCfg(terms={"g": ObservationTermCfg(func=mdp.projected_gravity)})},
        actions={"joint_pos": JointPositionActionCfg(joint_names=("hinge",))},
        rewards={"contacts": RewardTermCfg(func=mdp.undesired_contacts, weight=-1.0, params={"body_names": ("base", "arm")})},
    )
    env = ManagerBasedRlEnv(cfg, device="cpu")
    env.reset()
    data = env.scene["robot"].data
    up = torch.tensor([False, True])  # world 1's base 1 m up: in the air
    pos = data.root_pos_w.clone()
    pos[1, 2] = 1.0
    data.write_root_state(pos, data.root_quat_w, torch.zeros(2, 3), torch.zeros(2, 3), up)
    env.sim.forward()
    for _ in range(5):  # the resting box settles into its contact; the raised one falls a few millimetres
        env.step(torch.zeros(2, 1))
    undesired = mdp.undesired_contacts(RewardTermCfg(func=mdp.undesired_contacts, weight=-1.0, params={"body_names": ("base", "arm")}), env)
    assert undesired(env, body_names=("base", "arm")).tolist() == [1.0, 0.0]  # the resting base only, not the arm
    base = mdp.illegal_contact(RewardTermCfg(func=mdp.illegal_contact, weight=0.0, params={"body_names": ("base",)}), env)
    assert base(env, body_names=("base",)).tolist() == [True, False]
    arm = mdp.illegal_contact(RewardTermCfg(func=mdp.illegal_contact, weight=0.0, params={"body_names": ("arm",)}), env)
    assert arm(env, body_names=("arm",)).tolist() == [False, False]
    assert undesired(env, body_names=("base", "arm"), threshold=1e6).tolist() == [0.0, 0.0]  # 1 kg weighs 10 N
