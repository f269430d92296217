# locomimic-eval run_dir=runs/<task>/<agent>/<run> [num_envs=64] [episodes=64] [seed=0] [noise=false] [pushes=false] [clips=...]
run_dir: ???
checkpoint: null
num_envs: 64
episodes: null        # null: one full episode per env
seed: 0
noise: false          # observation noise (off: the policy sees clean observations)
pushes: false         # interval push events
sampling: sequence    # motion commands: sequence (every clip in turn, from frame 0) | start | uniform | adaptive | null (the run's own)
clips: null           # motion datasets: only the clips matching these patterns, e.g. clips="[walk_*,dance.npz]"
device: auto
torch_threads: auto  # CPU threads of torch: auto (1, see docs/performance.md), all, or a number
plan: null            # TD-MPC2 runs: false acts with the policy prior (fast on a CPU), null as trained (MPPI)
output: null          # default: <run_dir>/eval.json
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
hydra:
  output_subdir: null
  run: {dir: .}
