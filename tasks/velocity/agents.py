"""PPO for G1 velocity tracking, as overrides of PPO's defaults (``agents/ppo/config.yaml``).

Where the values come from: mjlab's ``UnitreeG1PPORunnerCfg`` (actor and critic 512-256-128 ELU, initial std
1.0, value loss 1.0 clipped, clip 0.2) and Isaac Lab's ``G1RoughPPORunnerCfg`` / rsl-rl's legged-gym defaults
(24 steps per env, learning rate 1e-3 adaptive to KL 0.01, gamma 0.99, lambda 0.95, 5 epochs of 4 mini-batches,
grad norm 1.0, entropy 0.01 (Isaac Lab's G1 uses 0.008)); the flat task's 256-128-128 network is Isaac Lab's
``G1FlatPPORunnerCfg``'s. Isaac Lab trains 3000 (rough) and 1500 (flat) iterations: ``locomimic-train iterations=...``.
"""

from __future__ import annotations


def _ppo(hidden: list[int]) -> dict:
    return {
        "num_steps_per_env": 24,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},  # one group, as Isaac Lab's velocity task
        "algorithm": {
            "learning_rate": 1.0e-3,
            "schedule": "adaptive",
            "desired_kl": 0.01,
            "gamma": 0.99,
            "lam": 0.95,
            "clip_param": 0.2,
            "value_loss_coef": 1.0,
            "use_clipped_value_loss": True,
            "entropy_coef": 0.01,
            "max_grad_norm": 1.0,
            "num_learning_epochs": 5,
            "num_mini_batches": 4,
        },
        "actor": {
            "hidden_dims": list(hidden),
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": {"init_std": 1.0},
        },
        "critic": {"hidden_dims": list(hidden), "activation": "elu", "obs_normalization": True},
    }


def velocity_rough_ppo_cfg() -> dict:
    return _ppo([512, 256, 128])


def velocity_flat_ppo_cfg() -> dict:
    return _ppo([256, 128, 128])
