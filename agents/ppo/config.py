"""Checks of PPO's config (rsl-rl's plain dict, ``config.yaml``) before the runner is built.

:func:`check_ppo_config`: every number finite, the keys of :data:`RULES` in their ranges, named as the
command line sets them (``agent.algorithm.learning_rate=nan: expected a positive number``).
:func:`check_ppo_memory`: the rollout storage and the update's mini-batches of ``num_envs`` worlds fit in
what the device has left once the env is built.
"""

from __future__ import annotations

from locomimic.utils.config import ConfigError
from locomimic.utils.memory import check_fits
from locomimic.utils.validation import between, check_config, count, non_negative, positive

RULES = {
    "num_steps_per_env": count(1),
    "save_interval": count(1),
    "log_interval": count(1),
    "clip_actions": positive(),
    "algorithm.learning_rate": positive(),
    "algorithm.desired_kl": positive(),
    "algorithm.gamma": between(0, 1, low_open=True),
    "algorithm.lam": between(0, 1),
    "algorithm.clip_param": positive(),
    "algorithm.value_loss_coef": non_negative(),
    "algorithm.entropy_coef": non_negative(),
    "algorithm.max_grad_norm": positive(),
    "algorithm.num_learning_epochs": count(1),
    "algorithm.num_mini_batches": count(1),
    "actor.hidden_dims": count(1),
    "critic.hidden_dims": count(1),
    "actor.distribution_cfg.init_std": positive(),
}
"""The range of each key below ``agent.`` that has one (null, where rsl-rl allows it, passes)."""


def check_ppo_config(cfg: dict, num_envs: int) -> None:
    """Raise a ConfigError naming every bad value of ``cfg``, and a mini-batch count above the transitions
    of one rollout (``num_envs x num_steps_per_env``)."""
    check_config(cfg, "agent", rules=RULES)
    batches = cfg.get("algorithm", {}).get("num_mini_batches", 1)
    transitions = num_envs * cfg.get("num_steps_per_env", 1)
    if batches > transitions:
        raise ConfigError(f"agent.algorithm.num_mini_batches={batches}: expected at most num_envs x num_steps_per_env "
                          f"= {transitions} (one transition a mini-batch at least)")


def ppo_bytes_per_world(cfg: dict, obs_dims: dict[str, int], num_actions: int) -> int:
    """Bytes a world adds to PPO's rollout and update, float32:

    - the rollout storage, ``T = num_steps_per_env`` steps of every observation group, the action, its mean
      and std, and 8 scalars (reward, done, value, return, advantage, log-prob ...);
    - the update: the ``T / num_mini_batches`` transitions a world gives each mini-batch, 6 floats for every
      input, hidden unit and output of the actor and the critic (the activations, their gradients, the
      mini-batch's copies: a factor fitted to RSS, docs/reliability.md).
    """
    steps = cfg.get("num_steps_per_env", 24)
    batches = cfg.get("algorithm", {}).get("num_mini_batches", 1)
    groups = cfg.get("obs_groups", {})
    actor_in = sum(obs_dims.get(g, 0) for g in groups.get("actor", ["policy"]))
    critic_in = sum(obs_dims.get(g, 0) for g in groups.get("critic", groups.get("actor", ["policy"])))
    hidden = sum(cfg.get("actor", {}).get("hidden_dims", [])) + sum(cfg.get("critic", {}).get("hidden_dims", []))
    storage = steps * (sum(obs_dims.values()) + 3 * num_actions + 8)
    update = -(-steps // batches) * 6 * (actor_in + critic_in + hidden + 2 * num_actions + 2)
    return 4 * (storage + update)


def check_ppo_memory(cfg: dict, env, device: str) -> None:
    """Refuse ``env.num_envs`` worlds whose PPO rollout and update do not fit in the device's free memory
    (the env is built by now: its own estimate counts toward the largest size that fits)."""
    dims = getattr(env, "observation_dims", None)
    if dims is None:  # an env that does not tell its observation widths: nothing to estimate
        return
    per_world = ppo_bytes_per_world(cfg, dims, env.num_actions)
    steps = cfg.get("num_steps_per_env")
    check_fits(env.num_envs, per_world, device, needs=f"PPO's rollout of {steps} steps and its update need",
               taken_per_world=getattr(env, "bytes_per_world", 0))
