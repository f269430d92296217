"""Weighted reward terms, scaled by the env step dt, with per-term episode sums for logging."""

from __future__ import annotations

import torch

from locomimic.managers.manager_base import active, build_term, masked_mean, reset_term
from locomimic.managers.manager_term_config import RewardTermCfg


class RewardManager:
    def __init__(self, cfg: dict[str, RewardTermCfg | None], env):
        self.env = env
        self.cfgs = {k: v for k, v in active(cfg).items() if v.weight != 0.0}
        self._terms = {name: build_term(name, c, env, "rewards") for name, c in self.cfgs.items()}
        n = env.num_envs
        self.episode_sums = {name: torch.zeros(n, device=env.device) for name in self._terms}
        self.step_reward = torch.zeros(n, len(self._terms), device=env.device)
        """The last step's weighted, dt-scaled value of each term, ``[num_envs, num_terms]``."""
        self.reward = torch.zeros(n, device=env.device)

    @property
    def term_names(self) -> list[str]:
        return list(self._terms)

    def compute(self, dt: float) -> torch.Tensor:
        """``sum_i w_i * r_i(env) * dt``, ``[num_envs]``."""
        self.reward.zero_()
        for k, (name, term) in enumerate(self._terms.items()):
            c = self.cfgs[name]
            value = term(self.env, **c.params) * (c.weight * dt)
            self.step_reward[:, k] = value
            self.episode_sums[name] += value
            self.reward += value
        return self.reward

    def reset(self, env_mask: torch.Tensor) -> dict[str, torch.Tensor]:
        """Per-term episode sums of the finishing episodes, normalised per second, as device scalars."""
        seconds = self.env.max_episode_length_s
        log = {}
        for name, term in self._terms.items():
            log[f"Episode_Reward/{name}"] = masked_mean(self.episode_sums[name], env_mask) / seconds
            self.episode_sums[name].masked_fill_(env_mask, 0.0)
            reset_term(term, env_mask)
        return log
