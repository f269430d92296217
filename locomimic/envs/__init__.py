"""The RL environment (:class:`ManagerBasedRlEnv`), its config and the rsl-rl adapter.

Names are imported from their modules at first use (:mod:`locomimic.utils.lazy`): a task's config
reaches :class:`ManagerBasedRlEnvCfg` without the simulator, tensordict or rsl-rl.
"""

from __future__ import annotations

from locomimic.utils.lazy import lazy_attributes

_HOMES = {
    "ManagerBasedRlEnv": "manager_based_rl_env",
    "ManagerBasedRlEnvCfg": "manager_based_rl_env_cfg",
    "RslRlVecEnv": "rsl_rl_vecenv",
}

__all__ = sorted(_HOMES)
__getattr__, __dir__ = lazy_attributes(__name__, _HOMES)
