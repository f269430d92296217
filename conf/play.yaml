# locomimic-play run_dir=runs/<task>/<agent>/<run> [num_envs=4] [steps=500] [video=play.mp4] [viewer=web]
# task=Tracking-Flat-G1-Play plays a tracking policy with the reference shown as a ghost;
# task=NAME without run_dir plays a task with no policy (actions=zero | random), e.g. to look at it in a viewer
run_dir: ???
task: null            # default: the run's own task
actions: zero         # without run_dir: zero or random (uniform in [-1, 1]) actions
checkpoint: null
num_envs: 4
steps: null           # env steps: 500; with a viewer, until Ctrl-C
seed: 0
device: auto
torch_threads: auto  # CPU threads of torch: auto (1, see docs/performance.md), all, or a number
plan: null            # TD-MPC2 runs: false acts with the policy prior (fast on a CPU), null as trained (MPPI)
video: null           # render env 0 offscreen: an .mp4 path, or a folder (no suffix) for PNG frames
viewer: none          # none | web (viser in a browser: the viewer extra) | native (MuJoCo's window); docs/viewer.md
host: 127.0.0.1       # viewer=web: the address served (127.0.0.1: this machine only)
port: 8080            # viewer=web: the port served
sampling: start       # motion commands: sequence | start | uniform | adaptive | null (the run's own)
clips: null           # motion datasets: only the clips matching these patterns, e.g. clips="[walk_*,dance.npz]"
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
hydra:
  output_subdir: null
  run: {dir: .}
