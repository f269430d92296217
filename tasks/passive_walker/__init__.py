"""Passive-dynamic walker: FSM expert demos, behaviour cloning, BC-initialised PPO (``docs/passive_walker.md``)."""

from locomimic.registry import register_task
from locomimic.tasks.passive_walker.walker_env_cfg import PassiveWalkerEnvCfg, walker_ppo_cfg

register_task(
    "PassiveWalker",
    PassiveWalkerEnvCfg,
    agents={"ppo": walker_ppo_cfg},
    description="Planar passive-dynamic biped walking down a virtual 11.5 deg slope (FSM expert, BC, PPO; CPU-friendly).",
)
