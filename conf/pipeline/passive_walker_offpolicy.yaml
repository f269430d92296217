# locomimic-pipeline passive_walker_offpolicy: FSM expert transitions -> SAC, MeanSAC and TD-MPC2, each seeded
# with them (agent.demos) and from scratch, same seeds and env steps. CPU defaults; `--quick` merges
# passive_walker_offpolicy_quick.yaml on top; `--set a.b=c` wins.
seed: 0
device: cpu
torch_threads: 1        # torch's intra-op pool stalls when other processes share the cores
runs_root: runs
episode_length_s: 10.0  # every rollout: demos, training, evaluations

demos:
  num_envs: 96          # 96 worlds x 313 steps = 30 048 transitions, as many as the BC demos
  steps: 313
  action_noise: [0.15, 0.05, 0.05]   # std of the executed hip [rad] / knee [m] targets (recorded as executed)

train:
  runners: [sac, meansac, tdmpc2]
  seeds: [0, 1, 2]
  num_envs: 32          # training worlds; one env step of all of them per iteration
  iterations: 1500      # 48 000 env steps per run
  eval_worlds: 8
  eval_interval: 250    # a frozen deterministic snapshot walks one 10 s episode every this many iterations

agents:                 # over each agent's registered defaults, for both arms
  sac: &sac
    actor_hidden_dims: [96, 96]
    critic_hidden_dims: [256, 256]
    actor_lr: 1.0e-3     # a clone of the gait needs about 4000 steps at 1e-3 (at 3e-4 it still falls after 2000)
    critic_lr: 3.0e-4
    policy_frequency: 1  # an actor step per critic step
    batch_size: 256
    num_updates_per_iteration: 4
    buffer_capacity_per_env: 4000
    learning_starts: 10
    log_interval: 250
  meansac:
    <<: *sac
  tdmpc2:
    latent_dim: 64
    enc_dim: 128
    mlp_dim: 128
    num_q: 2
    num_bins: 51
    lr: 1.0e-3           # as SAC's actor (a cloned actor at 3e-4 still fell after 2000 steps)
    batch_size: 128
    updates_per_collect: 2
    buffer_size: 200000
    seed_iterations: 10
    plan: false          # act with the policy prior: MPPI costs about 0.2 s per env step on this CPU
    explore_envs: 8
    log_interval: 250

seeded:                 # agent.demos of the seeded arm (its source is the demos stage's file)
  sac: &demos          # 4 updates per iteration: both weights reach 0 at the last of the 1500 iterations
    batch_fraction: 0.5
    fraction_updates: 6000
    batch_fraction_end: 0.0  # the share kept in every batch from then on (DDPGfD keeps some for good)
    bc_coef: 20.0        # 10 annealed to 0 at iteration 1250 never gave SAC a stable gait (seed 0)
    bc_updates: 6000
  meansac:
    <<: *demos
  tdmpc2:              # 2 updates per iteration: 0 at the last iteration too
    <<: *demos
    fraction_updates: 3000
    bc_updates: 3000
    pretrain_updates: 1000

final_eval_worlds: 8     # worlds per policy in the final 10 s deterministic evaluation
