"""Termination terms, split into terminal states (``terminated``) and time limits (``truncated``)."""

from __future__ import annotations

import torch

from locomimic.managers.manager_base import active, build_term, masked_mean, reset_term
from locomimic.managers.manager_term_config import TerminationTermCfg


class TerminationManager:
    def __init__(self, cfg: dict[str, TerminationTermCfg | None], env):
        self.env = env
        self.cfgs = active(cfg)
        self._terms = {name: build_term(name, c, env, "terminations") for name, c in self.cfgs.items()}
        n = env.num_envs
        self.terminated = torch.zeros(n, dtype=torch.bool, device=env.device)
        self.truncated = torch.zeros(n, dtype=torch.bool, device=env.device)
        self._dones = torch.zeros(n, len(self._terms), dtype=torch.bool, device=env.device)
        self.term_dones = {name: self._dones[:, k] for k, name in enumerate(self._terms)}
        """Each term's verdict of the last step, ``[num_envs]`` (views of one table)."""

    @property
    def term_names(self) -> list[str]:
        return list(self._terms)

    def compute(self) -> tuple[torch.Tensor, torch.Tensor]:
        self.terminated.zero_()
        self.truncated.zero_()
        for name, term in self._terms.items():
            c = self.cfgs[name]
            done = term(self.env, **c.params).bool()
            self.term_dones[name].copy_(done)
            if c.time_out:
                self.truncated |= done
            else:
                self.terminated |= done
        # a world that both fails and runs out of time ends as a failure
        self.truncated &= ~self.terminated
        return self.terminated, self.truncated

    @property
    def dones(self) -> torch.Tensor:
        return self.terminated | self.truncated

    def reset(self, env_mask: torch.Tensor) -> dict[str, torch.Tensor]:
        rates = masked_mean(self._dones.float(), env_mask)
        for term in self._terms.values():
            reset_term(term, env_mask)
        return {f"Episode_Termination/{name}": rates[k] for k, name in enumerate(self._terms)}
