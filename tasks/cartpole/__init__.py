"""Cart-pole balance: the example task, small enough to train on a CPU in a minute."""

from locomimic.registry import register_task
from locomimic.tasks.cartpole.cartpole_env_cfg import CartpoleEnvCfg, cartpole_ppo_cfg

register_task(
    "Cartpole",
    CartpoleEnvCfg,
    agents={"ppo": cartpole_ppo_cfg},
    description="Balance a pole on a PD position-controlled cart (example task; CPU-friendly).",
)
