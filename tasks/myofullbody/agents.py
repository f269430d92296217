"""PPO for MyoFullBody tracking: Table 13 of the LocoMimic report, as overrides of PPO's defaults (``agents/ppo/config.yaml``).

Table 13 gives: actor and critic 5 x 1024, SiLU, LayerNorm (eps 1e-5); 8192 envs (the env config's
default); 80 steps per env (a batch of 655 360); 128 mini-batches of 5120; 1 epoch; gamma 0.99; lambda
0.95; clip 0.2; value clip 0.2 (rsl-rl clips the value with ``clip_param``); entropy 0; initial action
std 3.0; running mean / std observation normalisation. It leaves out the learning rate, its schedule, the
value loss weight and the gradient clip: those are MuscleMimic's base full-body config (learning rate
4e-4, held fixed here where MuscleMimic anneals it linearly; value loss 0.5; gradient norm 1.0).
"""

from __future__ import annotations

HIDDEN_DIMS = [1024] * 5


def myofullbody_ppo_cfg() -> dict:
    network = {
        "class_name": "locomimic.tasks.myofullbody.networks:LayerNormMLPModel",  # rsl-rl imports it
        "hidden_dims": list(HIDDEN_DIMS),
        "activation": "silu",
        "layer_norm_eps": 1.0e-5,
        "obs_normalization": True,
    }
    return {
        "num_steps_per_env": 80,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": {
            "learning_rate": 4.0e-4,
            "schedule": "fixed",
            "gamma": 0.99,
            "lam": 0.95,
            "clip_param": 0.2,
            "use_clipped_value_loss": True,
            "value_loss_coef": 0.5,
            "entropy_coef": 0.0,
            "max_grad_norm": 1.0,
            "num_learning_epochs": 1,
            "num_mini_batches": 128,
        },
        "actor": {**network, "distribution_cfg": {"init_std": 3.0}},
        "critic": dict(network),
    }
