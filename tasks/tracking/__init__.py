"""G1 whole-body motion tracking (BeyondMimic-style), registered as ``Tracking-Flat-G1`` and variants."""

from locomimic.registry import register_task
from locomimic.tasks.tracking.agents import tracking_ppo_cfg

CFG = "locomimic.tasks.tracking.tracking_env_cfg"  # imported at first use: registering stays light

# Replay-buffer agents start episodes uniformly over the clip: adaptive sampling moves the start
# distribution under the replay buffer, which made the report's SAC diverge (its appendix D); the
# same holds for TD-MPC2's training windows from the same buffer.
OFF_POLICY_ENV = {agent: {"commands.motion.sampling_mode": "uniform"} for agent in ("sac", "meansac", "tdmpc2")}

register_task(
    "Tracking-Flat-G1",
    f"{CFG}:TrackingEnvCfg",
    agents={"ppo": tracking_ppo_cfg},
    description="Unitree G1 tracks a motion clip (default: the embedded walk) on flat ground; actor 160, critic 286.",
    agent_env=OFF_POLICY_ENV,
)
register_task(
    "Tracking-Flat-G1-NoStateEstimation",
    f"{CFG}:tracking_no_state_estimation_cfg",
    agents={"ppo": tracking_ppo_cfg},
    description="Tracking-Flat-G1 without the anchor position error and base linear velocity in the actor (154).",
    agent_env=OFF_POLICY_ENV,
)
register_task(
    "Tracking-Flat-G1-Play",
    f"{CFG}:tracking_play_cfg",
    agents={"ppo": tracking_ppo_cfg},
    description="Tracking-Flat-G1 for viewing: 4 worlds from the clip start, no noise or pushes, reference ghost.",
)
