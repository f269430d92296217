"""TD-MPC2 hyperparameters: one typed dataclass, defaults from the LocoMimic report (Tables 11-12).

The network defaults are the 5M-parameter single-task configuration of Table 12. One
``horizon`` is used both for the training sequences (the latent rollout of the loss) and for
MPPI planning, as in the report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from locomimic.rl.demo_config import DemosCfg
from locomimic.utils.config import DictConfigMixin
from locomimic.utils.validation import check_config, check_rules


@dataclass(kw_only=True)
class TdMpc2Cfg(DictConfigMixin):
    # --- world model (Table 12) ---
    obs_group: str = "policy"
    """Observation group the encoder reads as the state (e.g. ``"policy"`` or ``"critic"``)."""
    normalize_obs: bool = False
    """Running mean/std normalisation of the state in front of the encoder (part of the ONNX export).
    Observations are stored raw in the buffer and normalised with the current statistics."""
    latent_dim: int = 512
    """Size of the latent state ``z``; a multiple of ``simnorm_dim``."""
    enc_dim: int = 256
    """Hidden width of the encoder MLP."""
    num_enc_layers: int = 2
    """Linear layers of the encoder (the last one maps to ``latent_dim``)."""
    mlp_dim: int = 512
    """Hidden width of the dynamics, reward, termination, Q and policy MLPs (two hidden layers each)."""
    simnorm_dim: int = 8
    """Group size of SimNorm on the encoder and dynamics outputs (512 / 8 = 64 simplices)."""
    simnorm_temperature: float = 1.0
    """Softmax temperature of SimNorm."""
    num_q: int = 5
    """Q heads in the ensemble; TD targets and the policy loss use two of them drawn at random."""
    dropout: float = 0.01
    """Dropout after the first linear layer of each Q head (training only)."""
    num_bins: int = 101
    """Bins of the two-hot reward and value regression, evenly spaced in symlog space."""
    vmin: float = -10.0
    """Lowest bin, in symlog space (symexp(-10) ~ -22026)."""
    vmax: float = 10.0
    """Highest bin, in symlog space."""
    log_std_min: float = -10.0
    """Lower bound of the policy prior's log-std (the raw output is squashed into the bounds)."""
    log_std_max: float = 2.0
    """Upper bound of the policy prior's log-std."""

    # --- objective (Table 11) ---
    discount: float = 0.99
    """Discount factor gamma."""
    horizon: int = 5
    """Length H of the training sequences (H transitions, H + 1 observations) and of MPPI plans."""
    rho: float = 0.5
    """Temporal weight of the per-step losses: step t of the sequence is weighted ``rho ** t``."""
    consistency_coef: float = 20.0
    """c1: weight of the latent consistency loss (MSE to the encoded next observations)."""
    reward_coef: float = 0.1
    """c2: weight of the reward soft cross-entropy."""
    value_coef: float = 0.1
    """c3: weight of the Q soft cross-entropy (averaged over heads)."""
    termination_coef: float = 1.0
    """c4: weight of the termination binary cross-entropy."""
    entropy_coef: float = 1e-4
    """beta: entropy bonus of the policy prior's max-entropy objective."""
    tau: float = 0.01
    """Polyak rate of the target Q ensemble, applied after every update."""

    # --- optimisation (Table 11) ---
    lr: float = 3e-4
    """Adam learning rate of the world model and the policy prior."""
    enc_lr_scale: float = 0.3333
    """The encoder learns at ``lr * enc_lr_scale`` (1e-4 with the defaults)."""
    grad_clip_norm: float = 20.0
    """Gradient-norm clip of the world model and of the policy prior."""
    batch_size: int = 256
    """Sequences per gradient step."""
    updates_per_collect: int = 16
    """Gradient steps per iteration (one batched env step of all envs)."""
    buffer_size: int = 1_000_000
    """Total replay capacity in transitions, split evenly over the envs."""
    seed_iterations: int = 25
    """Iterations of uniform random actions (and no updates) at the start of training."""

    # --- MPPI planning (Table 11) ---
    plan: bool = True
    """Act with MPPI planning; False acts with the policy prior alone (cheaper)."""
    planning_dtype: Literal["float32", "bfloat16"] = "float32"
    """Precision of the world-model rollouts inside MPPI on CUDA (``bfloat16``: autocast, the
    sampling statistics stay float32). Planning evaluates ``num_envs x num_samples x horizon``
    model steps per decision, which bf16 matrix units run several times faster; training is
    float32 either way. float32 by default until bf16 planning has been timed and trained on a GPU."""
    mppi_iterations: int = 6
    """Refinement iterations of the sampling distribution per decision."""
    num_samples: int = 512
    """Action sequences evaluated per env and iteration, the policy-prior ones included."""
    num_pi_trajs: int = 24
    """Of the ``num_samples``, sequences rolled out with the policy prior."""
    num_elites: int = 64
    """Best sequences that refit the mean and std."""
    temperature: float = 0.5
    """Elite weights are ``exp(temperature * (value - max_value))``."""
    min_std: float = 0.05
    """Lower bound of the sampling std."""
    max_std: float = 2.0
    """Initial (and upper bound of the) sampling std."""
    explore_envs: int = 128
    """The first ``explore_envs`` envs add uniform noise to their planned actions during training
    (Appendix E.3); clipped to the number of envs; 0 disables it."""
    explore_noise: float = 0.3
    """Half-width of that uniform action noise."""

    # --- demonstrations ---
    demos: DemosCfg = field(default_factory=DemosCfg)
    """Demonstrations (:class:`~locomimic.rl.demo_config.DemosCfg`, :mod:`locomimic.rl.demo_mixing`): a
    pre-filled replay buffer, an annealed share of every batch of windows, an annealed behaviour-cloning
    term on the policy prior and ``demos.pretrain_updates`` world-model updates on them before the first
    env step; off unless ``demos.source``."""

    # --- bookkeeping ---
    seed: int = 0
    """Seed of network initialisation, planning noise and replay sampling."""
    log_interval: int = 10
    """Log metrics and print a progress line every this many iterations."""
    save_interval: int = 1000
    """Write ``model_<iteration>.pt`` every this many iterations (and at the end of ``learn``)."""

    def __post_init__(self) -> None:
        self.demos = DemosCfg.coerce(self.demos)
        check_config(self, "agent")  # every number finite, every int an integer
        checks = {
            **{f"{n} >= 1": getattr(self, n) >= 1 for n in ("latent_dim", "enc_dim", "mlp_dim", "simnorm_dim")},
            "latent_dim a multiple of simnorm_dim": self.simnorm_dim < 1 or self.latent_dim % self.simnorm_dim == 0,
            "simnorm_temperature > 0": self.simnorm_temperature > 0,
            "num_enc_layers >= 1": self.num_enc_layers >= 1,
            "num_q >= 2": self.num_q >= 2,
            "0 <= dropout < 1": 0 <= self.dropout < 1,
            "num_bins >= 2": self.num_bins >= 2,
            "vmin < vmax": self.vmin < self.vmax,
            "log_std_min < log_std_max": self.log_std_min < self.log_std_max,
            "0 < discount <= 1": 0 < self.discount <= 1,
            "horizon >= 1": self.horizon >= 1,
            "0 < rho <= 1": 0 < self.rho <= 1,
            "0 < tau <= 1": 0 < self.tau <= 1,
            **{f"{n} >= 0": getattr(self, n) >= 0
               for n in ("consistency_coef", "reward_coef", "value_coef", "termination_coef", "entropy_coef")},
            "lr > 0": self.lr > 0,
            "enc_lr_scale > 0": self.enc_lr_scale > 0,
            "grad_clip_norm > 0": self.grad_clip_norm > 0,
            "batch_size >= 1": self.batch_size >= 1,
            "updates_per_collect >= 0": self.updates_per_collect >= 0,
            "buffer_size >= 1": self.buffer_size >= 1,
            "seed_iterations >= 0": self.seed_iterations >= 0,
            "mppi_iterations >= 1": self.mppi_iterations >= 1,
            "planning_dtype 'float32' or 'bfloat16'": self.planning_dtype in ("float32", "bfloat16"),
            "0 <= num_pi_trajs < num_samples": 0 <= self.num_pi_trajs < self.num_samples,
            "1 <= num_elites <= num_samples": 1 <= self.num_elites <= self.num_samples,
            "temperature > 0": self.temperature > 0,
            "0 < min_std <= max_std": 0 < self.min_std <= self.max_std,
            "explore_envs >= 0": self.explore_envs >= 0,
            "explore_noise >= 0": self.explore_noise >= 0,
            "log_interval >= 1": self.log_interval >= 1,
            "save_interval >= 1": self.save_interval >= 1,
        }
        check_rules(self, checks, "agent")
