"""Cart-pole balance: the example task, small enough to train on a CPU in a minute."""

from locomimic.registry import register_task

CFG = "locomimic.tasks.cartpole.cartpole_env_cfg"  # imported at first use: registering stays light

register_task(
    "Cartpole",
    f"{CFG}:CartpoleEnvCfg",
    agents={"ppo": f"{CFG}:cartpole_ppo_cfg"},
    description="Balance a pole on a PD position-controlled cart (example task; CPU-friendly).",
)
