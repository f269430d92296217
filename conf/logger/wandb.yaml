# WANDB_MODE=offline (or mode: offline here) logs to the run folder without network.
backend: wandb
project: locomimic
mode: null
