# locomimic-train: `locomimic-train task=Cartpole agent=ppo env.num_envs=64 iterations=100`
# Deeper env fields: `+env.rewards.alive.weight=2.0` (checked against the task's env config).
# The top-level settings, their defaults and what each means: TrainSettings in locomimic/cli/settings.py
# (Hydra's `train_settings` node). The agent group: one entry per registered agent, its default config.
defaults:
  - train_settings
  - agent: ppo
  - logger: tensorboard
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

hydra:
  output_subdir: null
  run:
    dir: .
  sweep:  # -m: each job's run goes to runs/<task>/<agent>/ as usual; this folder keeps the sweep's multirun.yaml
    dir: ${runs_root}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ""  # no folder per job: a job writes nothing outside its run folder
  job:
    chdir: false
  # Hydra's own log stays off, except the launcher's lines saying which job has which overrides (-m)
  hydra_logging: &launcher_log
    formatters: {plain: {format: "[hydra] %(message)s"}}
    handlers: {console: {class: logging.StreamHandler, formatter: plain, stream: ext://sys.stdout}}
    loggers:
      hydra._internal.core_plugins.basic_launcher: {level: INFO, handlers: [console], propagate: false}
  job_logging: *launcher_log
