"""MyoFullBody whole-body motion tracking with muscles (LocoMimic report section 4.2), registered as
``Tracking-Flat-MyoFullBody`` (354 muscles, the report's) and ``Tracking-Flat-MyoFullBody-Full`` (416)."""

from locomimic.registry import register_task

CFG = "locomimic.tasks.myofullbody.tracking_env_cfg"  # imported at first use: registering stays light

# as the G1 task: replay-buffer agents start episodes uniformly over the clip
OFF_POLICY_ENV = {agent: {"commands.motion.sampling_mode": "uniform"} for agent in ("sac", "meansac", "tdmpc2")}

register_task(
    "Tracking-Flat-MyoFullBody",
    f"{CFG}:MyoFullBodyTrackingEnvCfg",
    agents={"ppo": "locomimic.tasks.myofullbody.agents:myofullbody_ppo_cfg"},
    description="MyoFullBody, fingers locked (354 muscles), tracks a clip (default: the retargeted walk); "
    "actor 2113, critic 2266 (the report's 2418: docs/musculoskeletal.md).",
    agent_env=OFF_POLICY_ENV,
)
register_task(
    "Tracking-Flat-MyoFullBody-Full",
    f"{CFG}:full_variant_cfg",
    agents={"ppo": "locomimic.tasks.myofullbody.agents:myofullbody_ppo_cfg"},
    description="Tracking-Flat-MyoFullBody with the fingers' 40 joints and 62 muscles (416 muscles); actor 2583, critic 2736.",
    agent_env=OFF_POLICY_ENV,
)
