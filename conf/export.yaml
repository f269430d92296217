# locomimic-export run_dir=runs/<task>/<agent>/<run> [checkpoint=...] [output=...]
run_dir: ???
checkpoint: null
output: null          # default: <run_dir>/policy.onnx
device: cpu
torch_threads: auto  # CPU threads of torch: auto (1, see docs/performance.md), all, or a number
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
hydra:
  output_subdir: null
  run: {dir: .}
