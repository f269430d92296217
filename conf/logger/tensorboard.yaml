backend: tensorboard
project: locomimic
