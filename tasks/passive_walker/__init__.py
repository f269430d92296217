"""Passive-dynamic walker: the task (its MDP and FSM expert) and, in :mod:`.curriculum`, the stages built
on it (demos, behaviour cloning, BC-initialised PPO; ``docs/passive_walker.md``)."""

from locomimic.conf import CONF_DIR
from locomimic.registry import register_pipeline, register_task

CFG = "locomimic.tasks.passive_walker.walker_env_cfg"  # imported at first use: registering stays light
CURRICULUM = "locomimic.tasks.passive_walker.curriculum"

register_task(
    "PassiveWalker",
    f"{CFG}:PassiveWalkerEnvCfg",
    agents={"ppo": f"{CFG}:walker_ppo_cfg"},
    description="Planar passive-dynamic biped walking down a virtual 11.5 deg slope (FSM expert, BC, PPO; CPU-friendly).",
)
register_pipeline(
    "passive_walker",
    task="PassiveWalker",
    run=f"{CURRICULUM}:run",
    summarize=f"{CURRICULUM}:summarize",
    config=CONF_DIR / "pipeline" / "passive_walker.yaml",
    quick_config=CONF_DIR / "pipeline" / "passive_walker_quick.yaml",
    description="FSM expert demos -> BC (4 losses) -> BC-seeded PPO [-> PPO from scratch], final evaluation, ONNX, sim2sim",
)
register_pipeline(
    "passive_walker_offpolicy",
    task="PassiveWalker",
    run=f"{CURRICULUM}:run_offpolicy",
    summarize=f"{CURRICULUM}:summarize_offpolicy",
    config=CONF_DIR / "pipeline" / "passive_walker_offpolicy.yaml",
    quick_config=CONF_DIR / "pipeline" / "passive_walker_offpolicy_quick.yaml",
    description="FSM expert transitions -> SAC, MeanSAC, TD-MPC2, each seeded with them and from scratch; table, curves",
)
