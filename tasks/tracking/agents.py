"""PPO for G1 tracking: Tables 7 and 8 of the LocoMimic report, as overrides of PPO's defaults
(``agents/ppo/config.yaml``).

The values are set here even where they equal the generic defaults, so that this file alone reads
as the report's tables.
"""

from __future__ import annotations


def tracking_ppo_cfg() -> dict:
    return {
        "num_steps_per_env": 24,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": {
            "learning_rate": 1.0e-3,
            "schedule": "adaptive",
            "desired_kl": 0.01,
            "gamma": 0.99,
            "lam": 0.95,
            "clip_param": 0.2,
            "value_loss_coef": 1.0,
            "use_clipped_value_loss": True,
            "entropy_coef": 0.005,
            "max_grad_norm": 1.0,
            "num_learning_epochs": 5,
            "num_mini_batches": 4,
        },
        "actor": {
            "hidden_dims": [512, 256, 128],
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": {"init_std": 1.0},
        },
        "critic": {"hidden_dims": [512, 256, 128], "activation": "elu", "obs_normalization": True},
    }
