"""Observation groups: terms computed, corrupted (noise), clipped, scaled, stacked over history, concatenated."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from locomimic.managers.manager_base import active, build_term, reset_term
from locomimic.managers.manager_term_config import GaussianNoiseCfg, ObservationGroupCfg, UniformNoiseCfg


class ObservationManager:
    def __init__(self, cfg: dict[str, ObservationGroupCfg | None], env):
        self.env = env
        self.groups = active(cfg)
        self._terms: dict[str, dict] = {}
        self._history: dict[tuple[str, str], torch.Tensor] = {}
        self._fresh = torch.ones(env.num_envs, dtype=torch.bool, device=env.device)
        self.term_dims: dict[str, dict[str, int]] = {}
        for gname, group in self.groups.items():
            terms = {}
            for tname, tcfg in active(group.terms).items():
                terms[tname] = build_term(tname, tcfg, env, f"observations.{gname}")
            self._terms[gname] = terms
        # dimensions from one evaluation at start-up
        self.group_dims: dict[str, int] = {}
        for gname, terms in self._terms.items():
            dims = {}
            for tname, term in terms.items():
                tcfg = self.groups[gname].terms[tname]
                value = term(env, **tcfg.params)
                if value.shape[0] != env.num_envs:
                    raise ValueError(
                        f"observations.{gname}.{tname}: term returned shape {tuple(value.shape)};"
                        f" expected leading dimension num_envs={env.num_envs}"
                    )
                h = self._history_length(gname, tname)
                d = value.reshape(env.num_envs, -1).shape[1]
                dims[tname] = d * max(h, 1)
                if h > 0:
                    self._history[(gname, tname)] = torch.zeros(env.num_envs, h, d, device=env.device)
            self.term_dims[gname] = dims
            self.group_dims[gname] = sum(dims.values())

    def _history_length(self, gname: str, tname: str) -> int:
        group = self.groups[gname]
        return group.history_length if group.history_length is not None else group.terms[tname].history_length

    @property
    def term_names(self) -> dict[str, list[str]]:
        return {g: list(t) for g, t in self._terms.items()}

    def reset(self, env_mask: torch.Tensor) -> None:
        """Histories of the reset worlds restart from their next observation."""
        self._fresh |= env_mask
        for terms in self._terms.values():
            for term in terms.values():
                reset_term(term, env_mask)

    def compute(self, update_history: bool = True) -> TensorDict:
        env = self.env
        out = {}
        for gname, terms in self._terms.items():
            group = self.groups[gname]
            parts = []
            for tname, term in terms.items():
                tcfg = group.terms[tname]
                x = term(env, **tcfg.params).reshape(env.num_envs, -1).float()
                if group.enable_corruption and env.noise_enabled and tcfg.noise is not None:
                    x = x + _sample_noise(tcfg.noise, x)
                if tcfg.clip is not None:
                    x = x.clamp(*tcfg.clip)
                if tcfg.scale is not None:
                    x = x * tcfg.scale
                key = (gname, tname)
                if key in self._history:
                    buf = self._history[key]
                    fresh = self._fresh.view(-1, 1, 1)
                    rolled = torch.cat((buf[:, 1:], x.unsqueeze(1)), dim=1)
                    stacked = torch.where(fresh, x.unsqueeze(1).expand_as(buf), rolled)
                    if update_history:
                        buf.copy_(stacked)
                    x = stacked.reshape(env.num_envs, -1)
                parts.append(x)
            out[gname] = torch.cat(parts, dim=-1) if group.concatenate_terms else parts
        if update_history:
            self._fresh.zero_()
        return TensorDict(out, batch_size=[env.num_envs], device=env.device)


def _sample_noise(cfg, x: torch.Tensor) -> torch.Tensor:
    if isinstance(cfg, UniformNoiseCfg):
        return torch.rand_like(x) * (cfg.n_max - cfg.n_min) + cfg.n_min
    if isinstance(cfg, GaussianNoiseCfg):
        return torch.randn_like(x) * cfg.std + cfg.mean
    raise TypeError(f"unknown noise config {cfg!r}")
