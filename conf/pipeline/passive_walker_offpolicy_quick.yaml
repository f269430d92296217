# Smoke-test sizes (about a minute): merged over passive_walker_offpolicy.yaml by `--quick`.
demos: {num_envs: 8, steps: 40}
train: {seeds: [0], num_envs: 4, iterations: 6, eval_worlds: 2, eval_interval: 3}
agents:
  sac: {actor_hidden_dims: [16, 16], critic_hidden_dims: [16, 16], batch_size: 32, learning_starts: 2}
  meansac: {actor_hidden_dims: [16, 16], critic_hidden_dims: [16, 16], batch_size: 32, learning_starts: 2}
  tdmpc2: {latent_dim: 16, enc_dim: 16, mlp_dim: 16, batch_size: 16, seed_iterations: 2, buffer_size: 4000}
seeded:
  tdmpc2: {pretrain_updates: 3}
final_eval_worlds: 2
episode_length_s: 0.2
