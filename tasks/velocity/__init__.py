"""G1 velocity-command locomotion: ``Velocity-Flat-G1``, ``Velocity-Rough-G1`` (generated terrain) and ``-Play``."""

from locomimic.registry import register_task

CFG = "locomimic.tasks.velocity.velocity_env_cfg"  # imported at first use: registering stays light
PPO = "locomimic.tasks.velocity.agents"

register_task(
    "Velocity-Flat-G1",
    f"{CFG}:VelocityFlatEnvCfg",
    agents={"ppo": f"{PPO}:velocity_flat_ppo_cfg"},
    description="Unitree G1 follows a commanded base velocity (x, y, yaw rate) on flat ground.",
)
register_task(
    "Velocity-Flat-G1-Play",
    f"{CFG}:velocity_flat_play_cfg",
    agents={"ppo": f"{PPO}:velocity_flat_ppo_cfg"},
    description="Velocity-Flat-G1 for viewing: 16 worlds, no noise or pushes.",
)
register_task(
    "Velocity-Rough-G1",
    f"{CFG}:VelocityRoughEnvCfg",
    agents={"ppo": f"{PPO}:velocity_rough_ppo_cfg"},
    description="Velocity-Flat-G1 on generated terrain (stairs, slopes, roughness, boxes) with a height scan and "
    "a terrain-level curriculum.",
)
register_task(
    "Velocity-Rough-G1-Play",
    f"{CFG}:velocity_rough_play_cfg",
    agents={"ppo": f"{PPO}:velocity_rough_ppo_cfg"},
    description="Velocity-Rough-G1 for viewing: 16 worlds over every level, no noise, pushes or curriculum.",
)
