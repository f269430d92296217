# PPO's defaults (agent=ppo): rsl-rl OnPolicyRunner configuration (rsl-rl-lib 5.5), plus save_interval,
# log_interval, clip_actions and store_code_state of locomimic's PpoRunner. Tasks register overrides of these values;
# command-line overrides (agent.algorithm.learning_rate=3e-4) win over both.
num_steps_per_env: 24
save_interval: 50
log_interval: 1
clip_actions: null
# true: rsl-rl's code-state logging, git/<repo>.diff (commit, status, uncommitted diff) of the locomimic checkout
# into the run folder (uploaded with logger=wandb). Off by default: see docs/agents.md.
store_code_state: false
check_for_nan: true
obs_groups:
  actor: [policy]
algorithm:
  class_name: PPO
  learning_rate: 1.0e-3
  schedule: adaptive
  desired_kl: 0.01
  gamma: 0.99
  lam: 0.95
  clip_param: 0.2
  value_loss_coef: 1.0
  use_clipped_value_loss: true
  entropy_coef: 0.005
  max_grad_norm: 1.0
  num_learning_epochs: 5
  num_mini_batches: 4
actor:
  class_name: MLPModel
  hidden_dims: [512, 256, 128]
  activation: elu
  obs_normalization: true
  distribution_cfg:
    class_name: GaussianDistribution
    init_std: 1.0
    std_type: scalar
critic:
  class_name: MLPModel
  hidden_dims: [512, 256, 128]
  activation: elu
  obs_normalization: true
