"""Passive-dynamic walker: the task (its MDP and FSM expert) and, in :mod:`.curriculum`, the stages built
on it (demos, behaviour cloning, BC-initialised PPO; ``docs/passive_walker.md``)."""

from locomimic.conf import CONF_DIR
from locomimic.registry import register_pipeline, register_task
from locomimic.tasks.passive_walker import curriculum
from locomimic.tasks.passive_walker.walker_env_cfg import PassiveWalkerEnvCfg, walker_ppo_cfg

register_task(
    "PassiveWalker",
    PassiveWalkerEnvCfg,
    agents={"ppo": walker_ppo_cfg},
    description="Planar passive-dynamic biped walking down a virtual 11.5 deg slope (FSM expert, BC, PPO; CPU-friendly).",
)
register_pipeline(
    "passive_walker",
    task="PassiveWalker",
    run=curriculum.run,
    summarize=curriculum.summarize,
    config=CONF_DIR / "pipeline" / "passive_walker.yaml",
    quick_config=CONF_DIR / "pipeline" / "passive_walker_quick.yaml",
    description="FSM expert demos -> BC (4 losses) -> BC-seeded PPO [-> PPO from scratch], final evaluation, ONNX, sim2sim",
)
