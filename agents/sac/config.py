"""SAC / MeanSAC hyperparameters: one typed dataclass, defaults from the LocoMimic report (Tables 9-10).

MeanSAC is not a separate algorithm here but two switches on :class:`SacCfg`: ``layer_norm`` (LayerNorm
in the critics) and ``mean_q`` (the mean of the two Q values instead of the minimum, in both the
critic target and the actor loss; report eq. 4-5). :func:`mean_sac_cfg` sets both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from locomimic.rl.demo_config import DemosCfg
from locomimic.utils.config import ConfigError, DictConfigMixin
from locomimic.utils.validation import check_config, check_rules


@dataclass(kw_only=True)
class SacCfg(DictConfigMixin):
    # --- networks (Table 10) ---
    actor_hidden_dims: list[int] = field(default_factory=lambda: [512, 512])
    """Hidden layer widths of the actor MLP (SiLU activations)."""
    critic_hidden_dims: list[int] = field(default_factory=lambda: [768, 768])
    """Hidden layer widths of each of the two critic MLPs (SiLU activations)."""
    log_std_min: float = -5.0
    """Lower bound of the actor's log standard deviation (before the tanh squash)."""
    log_std_max: float = 0.0
    """Upper bound of the actor's log standard deviation; the raw head output is mapped smoothly
    into ``[log_std_min, log_std_max]`` with a tanh so the bound never kills the gradient."""
    layer_norm: bool = False
    """LayerNorm after every hidden linear layer of the critics (MeanSAC: True)."""
    distributional: bool = False
    """Categorical (C51-style) critic over ``num_atoms`` fixed atoms in ``[v_min, v_max]`` instead of a
    scalar Q head. Table 10 lists a scalar head, so the default is off."""
    num_atoms: int = 101
    """Number of atoms of the categorical critic."""
    v_min: float = -10.0
    """Smallest atom of the categorical critic; should cover the lowest discounted return,
    roughly ``r_min / (1 - gamma)``. Targets outside ``[v_min, v_max]`` are clamped."""
    v_max: float = 10.0
    """Largest atom of the categorical critic; roughly ``r_max / (1 - gamma)``."""

    # --- objective (Table 9, eq. 4-5) ---
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak rate of the target critics, applied after every critic update."""
    mean_q: bool = False
    """Use the mean of the two critics instead of the minimum (clipped double-Q), in both the critic
    target and the actor loss (MeanSAC: True)."""
    alpha_init: float = 0.01
    """Initial entropy temperature alpha (Table 9; Algorithm 2 of the report says 0.001)."""
    target_entropy_ratio: float = 0.5
    """Target entropy is ``-target_entropy_ratio * num_actions`` nats: the usual SAC heuristic
    (``-|A|``) scaled by the ratio. Alpha grows while the policy entropy is below it."""
    learn_alpha: bool = True
    """Tune alpha automatically toward the target entropy; False keeps ``alpha_init`` fixed."""

    # --- optimisation (Table 9) ---
    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    alpha_lr: float = 3e-4
    """Adam learning rate of log(alpha)."""
    batch_size: int = 8192
    """Transitions per gradient step, sampled uniformly from the replay buffer."""
    num_updates_per_iteration: int = 4
    """Critic gradient steps per iteration."""
    policy_frequency: int = 2
    """Delayed actor (and alpha) updates: one actor step every ``policy_frequency`` critic steps."""
    max_grad_norm: float | None = None
    """Clip the gradient norm of the actor and of the critics to this value; None disables clipping
    (the report does not clip)."""

    # --- data ---
    num_steps_per_iteration: int = 1
    """Batched env steps (over all envs) collected per iteration before the gradient steps."""
    buffer_capacity_per_env: int = 1024
    """Replay capacity in transitions per env; the buffer holds ``capacity * num_envs`` transitions."""
    learning_starts: int = 10
    """Iterations of uniform random actions before the first gradient step. After a resume the
    buffer is empty again, and updates wait until it holds as many steps per env."""
    normalize_obs: bool = True
    """Running mean/std normalisation of actor and critic inputs (stored raw, normalised at use)."""
    actor_obs_group: str = "policy"
    """Observation group the actor reads."""
    critic_obs_group: str = "critic"
    """Observation group the critics read; falls back to ``actor_obs_group`` when the env lacks it."""
    demos: DemosCfg = field(default_factory=DemosCfg)
    """Demonstrations (:class:`~locomimic.rl.demo_config.DemosCfg`, :mod:`locomimic.rl.demo_mixing`): a pre-filled replay buffer, an annealed
    share of every batch and an annealed behaviour-cloning term on the actor; off unless ``demos.source``."""

    # --- bookkeeping ---
    seed: int = 0
    """Seed of network initialisation, exploration noise and replay sampling."""
    log_interval: int = 10
    """Print a progress line every this many iterations (metrics are logged every iteration)."""
    save_interval: int = 1000
    """Write ``model_<iteration>.pt`` every this many iterations (and at the end of ``learn``)."""

    def __post_init__(self) -> None:
        self.demos = DemosCfg.coerce(self.demos)
        if self.demos.pretrain_updates:
            raise ConfigError(f"SacCfg.demos.pretrain_updates={self.demos.pretrain_updates}: only TD-MPC2 pre-trains "
                              f"on demonstrations; SAC and MeanSAC take 0")  # fmt: skip
        check_config(self, "agent")  # every number finite, every int an integer
        checks = {
            "log_std_min < log_std_max": self.log_std_min < self.log_std_max,
            "v_min < v_max": self.v_min < self.v_max,
            "num_atoms >= 2": self.num_atoms >= 2,
            "0 < gamma <= 1": 0 < self.gamma <= 1,
            "0 < tau <= 1": 0 < self.tau <= 1,
            "alpha_init > 0": self.alpha_init > 0,
            "actor_lr > 0": self.actor_lr > 0,
            "critic_lr > 0": self.critic_lr > 0,
            "alpha_lr > 0": self.alpha_lr > 0,
            "actor_hidden_dims >= 1 each": all(d >= 1 for d in self.actor_hidden_dims),
            "critic_hidden_dims >= 1 each": all(d >= 1 for d in self.critic_hidden_dims),
            "batch_size >= 1": self.batch_size >= 1,
            "num_updates_per_iteration >= 0": self.num_updates_per_iteration >= 0,
            "policy_frequency >= 1": self.policy_frequency >= 1,
            "num_steps_per_iteration >= 1": self.num_steps_per_iteration >= 1,
            "buffer_capacity_per_env >= 1": self.buffer_capacity_per_env >= 1,
            "learning_starts >= 0": self.learning_starts >= 0,
            "log_interval >= 1": self.log_interval >= 1,
            "save_interval >= 1": self.save_interval >= 1,
            "max_grad_norm is None or > 0": self.max_grad_norm is None or self.max_grad_norm > 0,
        }
        check_rules(self, checks, "agent")


def replay_bytes_per_env(cfg: SacCfg, obs_dims: dict[str, int], num_actions: int) -> int:
    """Bytes of one env's replay storage (:class:`~locomimic.rl.ReplayBuffer`, allocated in full when the runner
    is built): ``buffer_capacity_per_env`` transitions of the actor's and the critic's observation groups
    (and the next ones), the action and the reward in float32, and two flags."""
    critic = cfg.critic_obs_group if cfg.critic_obs_group in obs_dims else cfg.actor_obs_group
    obs = sum(obs_dims.get(g, 0) for g in {cfg.actor_obs_group, critic})
    return cfg.buffer_capacity_per_env * (4 * (2 * obs + num_actions + 1) + 2)


def mean_sac_cfg(**overrides: Any) -> SacCfg:
    """MeanSAC (report section 4.1): LayerNorm critics and mean-of-two-Q in target and actor loss."""
    return SacCfg.from_dict({"layer_norm": True, "mean_q": True, **overrides})
