backend: none
project: locomimic
