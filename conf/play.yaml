# locomimic-play run_dir=runs/<task>/<agent>/<run> [num_envs=4] [steps=500] [video=play.mp4]
# task=Tracking-Flat-G1-Play plays a tracking policy with the reference shown as a ghost
run_dir: ???
task: null            # default: the run's own task
checkpoint: null
num_envs: 4
steps: 500
seed: 0
device: auto
torch_threads: auto  # CPU threads of torch: auto (1, see docs/performance.md), all, or a number
plan: null            # TD-MPC2 runs: false acts with the policy prior (fast on a CPU), null as trained (MPPI)
video: null           # render env 0 offscreen: an .mp4 path, or a folder (no suffix) for PNG frames
sampling: start       # motion commands: start | uniform | adaptive | null (the run's own)
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
hydra:
  output_subdir: null
  run: {dir: .}
