"""Adapter from :class:`ManagerBasedRlEnv` to rsl-rl's ``VecEnv`` contract."""

from __future__ import annotations

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from locomimic.envs.manager_based_rl_env import ManagerBasedRlEnv
from locomimic.utils.config import cfg_to_dict


class _CfgView:
    """The env config as rsl-rl's log writers want it (``to_dict()``)."""

    def __init__(self, cfg):
        self._cfg = cfg

    def to_dict(self) -> dict:
        return cfg_to_dict(self._cfg)


class RslRlVecEnv(VecEnv):
    """rsl-rl sees ``dones = terminated | truncated`` and ``extras["time_outs"]`` for bootstrapping."""

    def __init__(self, env: ManagerBasedRlEnv, clip_actions: float | None = None):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_episode_length
        self.device = env.device
        self.cfg = _CfgView(env.cfg)
        self.clip_actions = clip_actions
        self._obs, _ = env.reset()

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.env.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self.env.episode_length_buf.copy_(value)

    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        if self.clip_actions is not None:
            actions = actions.clamp(-self.clip_actions, self.clip_actions)
        obs, reward, terminated, truncated, extras = self.env.step(actions)
        self._obs = obs
        return obs, reward, (terminated | truncated).long(), extras
