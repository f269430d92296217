# locomimic-pipeline passive_walker: demos -> behaviour cloning (4 losses) -> BC-seeded PPO [-> scratch PPO].
# CPU defaults (2 cores, about 3.5 minutes); `--quick` merges passive_walker_quick.yaml on top; `--set a.b=c` wins.
seed: 0
device: cpu
torch_threads: 1        # torch's intra-op pool stalls when other processes share the cores (40x slower updates)
runs_root: runs
episode_length_s: 10.0  # every rollout: demos' env, BC and final evaluations, PPO training

demos:
  num_envs: 96          # 96 worlds x 313 steps = 30 048 pairs (3.1 s of walking per world at 100 Hz)
  steps: 313
  action_noise: [0.15, 0.05, 0.05]   # std of the executed hip [rad] / knee [m] targets; labels stay clean

bc:
  hidden_dims: [96, 96]  # 10.8 k parameters; the PPO actor has the same layout
  activation: elu
  epochs: 60
  batch_size: 256
  learning_rate: 1.0e-3
  heldout_fraction: 0.2
  eval_worlds: 8         # worlds per loss in the 10 s rollouts

ppo:
  num_envs: 256
  iterations: 24
  eval_worlds: 8
  eval_interval: 2
  reward_scale: 1.0
  hidden_dims: [96, 96]
  seeds: [0]
  bc_seeded:             # the BC gait tolerates about 0.01 of action noise and breaks under lr 1e-3
    init_std: 0.01
    learning_rate: 1.0e-4
    lr_schedule: fixed
    imitation_coef: 10.0
    anneal_iterations: 16
    schedule: linear
    critic_warmup_iterations: 3
  scratch:               # the write-up's PPO, with rsl-rl's KL-adaptive step
    init_std: 0.1
    learning_rate: 1.0e-3
    lr_schedule: adaptive

final_eval_worlds: 8     # worlds per policy in the final 10 s deterministic evaluation
video: true
