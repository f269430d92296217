"""MPPI in latent space, batched over all envs at once.

Per env and decision: ``num_pi_trajs`` action sequences come from rolling out the policy prior,
the other ``num_samples - num_pi_trajs`` from a Gaussian ``N(mean, std)`` over ``[horizon, A]``.
Each sequence is scored by the model's ``horizon``-step return plus a bootstrapped value; the
``num_elites`` best refit the Gaussian with weights ``exp(temperature * (value - max))``; after
``mppi_iterations`` one elite is drawn by weight and its first action executed.

The mean is warm-started from the previous decision shifted by one step; envs that just reset
start from zero. All tensors are ``[num_envs, num_samples, horizon, A]``-shaped; the only Python
loops are over MPPI iterations and horizon steps.
"""

from __future__ import annotations

from typing import Protocol

import torch

from locomimic.agents.tdmpc2.config import TdMpc2Cfg


class PlanningModel(Protocol):
    """What MPPI needs from a latent model (:class:`~locomimic.agents.tdmpc2.world_model.WorldModel` has it).

    ``z`` is ``[..., latent_dim]``, ``a`` is ``[..., A]``; scalar outputs are ``[...]``.
    """

    def next(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor: ...

    def expected_reward(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor: ...

    def continue_prob(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Probability that the episode goes on after taking ``a`` in ``z``."""

    def value(self, z: torch.Tensor) -> torch.Tensor:
        """Bootstrapped value of ``z`` under the policy prior."""

    def pi(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(mean action, sampled action, log-probability)``; the planner uses the sample."""


class MppiPlanner:
    """Holds the warm-start mean ``[num_envs, horizon, A]`` of each env between decisions."""

    def __init__(self, cfg: TdMpc2Cfg, num_envs: int, action_dim: int, device: str | torch.device = "cpu"):
        self.cfg = cfg
        self.num_envs = num_envs
        self.action_dim = action_dim
        self.device = torch.device(device)
        self.mean = torch.zeros(num_envs, cfg.horizon, action_dim, device=self.device)
        self.has_mean = torch.zeros(num_envs, dtype=torch.bool, device=self.device)  # False: no warm start

    def reset(self, env_mask: torch.Tensor | None = None) -> None:
        """Forget the warm start of the envs in ``env_mask`` ``[num_envs]`` bool (all if None)."""
        if env_mask is None:
            self.has_mean.zero_()
        else:
            self.has_mean &= ~env_mask.to(self.device)

    def _precision(self, device: torch.device):
        """bf16 autocast for the model rollouts on CUDA when ``planning_dtype`` asks for it."""
        enabled = self.cfg.planning_dtype == "bfloat16" and device.type == "cuda"
        return torch.autocast("cuda", dtype=torch.bfloat16, enabled=enabled)

    @torch.no_grad()
    def estimate_value(self, model: PlanningModel, z: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Model return ``[N, S]`` of sequences ``actions`` ``[N, S, H, A]`` from latents ``z`` ``[N, S, L]``.

        ``sum_t gamma^t p_t r_t + gamma^H p_H V(z_H)`` where ``p_t`` is the predicted probability
        of being alive at step ``t`` (the product of the continue probabilities before it).
        """
        ret = torch.zeros(z.shape[:-1], device=z.device)
        discount, alive = 1.0, torch.ones_like(ret)
        for t in range(actions.shape[2]):
            a = actions[:, :, t]
            ret = ret + discount * alive * model.expected_reward(z, a)
            alive = alive * model.continue_prob(z, a)
            z = model.next(z, a)
            discount *= self.cfg.discount
        return ret + discount * alive * model.value(z)

    @torch.no_grad()
    def plan(self, model: PlanningModel, z: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        """First actions ``[N, A]`` of the planned sequences for latents ``z`` ``[N, latent_dim]``.

        ``deterministic`` skips the final exploration noise (``std`` of the first step); the
        sampling inside MPPI stays random either way.
        """
        cfg = self.cfg
        n, h, a_dim = z.shape[0], cfg.horizon, self.action_dim
        s, p, k = cfg.num_samples, cfg.num_pi_trajs, cfg.num_elites
        if n != self.num_envs:
            raise ValueError(f"MppiPlanner: got {n} latents, the planner holds warm starts for {self.num_envs} envs")
        actions = torch.empty(n, s, h, a_dim, device=z.device)  # [N, S, H, A]
        if p > 0:
            z_pi = z.unsqueeze(1).expand(n, p, -1)
            for t in range(h):
                actions[:, :p, t] = model.pi(z_pi)[1]
                if t < h - 1:
                    z_pi = model.next(z_pi, actions[:, :p, t])
        z = z.unsqueeze(1).expand(n, s, -1)  # [N, S, L]

        mean = torch.zeros(n, h, a_dim, device=z.device)
        mean[:, :-1] = self.mean[:, 1:] * self.has_mean.view(n, 1, 1)
        std = torch.full((n, h, a_dim), cfg.max_std, device=z.device)
        for _ in range(cfg.mppi_iterations):
            noise = torch.randn(n, s - p, h, a_dim, device=z.device)
            actions[:, p:] = (mean.unsqueeze(1) + std.unsqueeze(1) * noise).clamp(-1, 1)
            with self._precision(z.device):
                value = self.estimate_value(model, z, actions).float().nan_to_num(0.0)  # [N, S]
            elite_value, elite_idx = value.topk(k, dim=1)  # [N, K]
            elite_actions = actions.gather(1, elite_idx.view(n, k, 1, 1).expand(n, k, h, a_dim))  # [N, K, H, A]
            score = torch.exp(cfg.temperature * (elite_value - elite_value.max(1, keepdim=True).values))
            score = score / score.sum(1, keepdim=True)  # [N, K]
            w = score.view(n, k, 1, 1)
            mean = (w * elite_actions).sum(1)
            std = ((w * (elite_actions - mean.unsqueeze(1)).pow(2)).sum(1)).sqrt().clamp(cfg.min_std, cfg.max_std)

        choice = torch.multinomial(score, 1).squeeze(1)  # [N]
        action = elite_actions[torch.arange(n, device=z.device), choice, 0]  # [N, A]
        if not deterministic:
            action = (action + std[:, 0] * torch.randn_like(action)).clamp(-1, 1)
        self.mean.copy_(mean)
        self.has_mean.fill_(True)
        return action
