# Smoke-test sizes (a minute or two): merged over passive_walker.yaml by `--quick`.
demos: {num_envs: 8, steps: 60}
bc: {epochs: 2, eval_worlds: 2}
ppo: {num_envs: 8, iterations: 2, eval_worlds: 2, eval_interval: 1, bc_seeded: {anneal_iterations: 2, critic_warmup_iterations: 1}}
final_eval_worlds: 2
episode_length_s: 0.5    # BC and final rollouts
