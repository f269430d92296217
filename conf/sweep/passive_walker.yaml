# Hydra multirun over reward scale x learning rate x network size for BC-seeded walker PPO:
#   python -m locomimic.tasks.passive_walker.curriculum.sweep -m demos=runs/PassiveWalker/pipeline/<run>/demos.npz
# runs the grid in hydra.sweeper.params (override any axis on the command line, e.g. net=small,medium,large);
# each job trains BC (MSE) for its network, then PPO for `iterations`, then evaluates deterministically
# and writes result.json; at the end summary.md and sweep.png land in the sweep folder.
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

demos: null            # a demos.npz; null collects fresh demos in every job (pipeline demo settings)
reward_scale: 1.0
learning_rate: 1.0e-4
net: medium
nets:                  # hidden layers of actor, critic and BC policy
  small: [64, 64]
  medium: [96, 96]
  large: [256, 256]
iterations: 6
num_envs: 128
critic_warmup_iterations: 2
eval_worlds: 8
episode_length_s: 10.0
bc_epochs: 60
seed: 0
device: cpu

hydra:
  sweeper:
    params:
      reward_scale: 0.5,1.0
      learning_rate: 1e-4,1e-3
      net: medium
  sweep:
    dir: runs/PassiveWalker/sweep/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  run:
    dir: runs/PassiveWalker/sweep/single-${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
  callbacks:
    summary:
      _target_: locomimic.tasks.passive_walker.curriculum.sweep.SweepSummary
