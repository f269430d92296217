"""Manager-based RL environments and their adapters."""

from locomimic.envs.manager_based_rl_env import ManagerBasedRlEnv, ManagerBasedRlEnvCfg
from locomimic.envs.rsl_rl_vecenv import RslRlVecEnv

__all__ = ["ManagerBasedRlEnv", "ManagerBasedRlEnvCfg", "RslRlVecEnv"]
