"""The TD-MPC2 update: one gradient step of the world model, then one of the policy prior.

Given a batch of windows (:class:`~locomimic.rl.replay.Window`: the state group ``obs [H+1, B, D]``,
``action [H, B, A]``, ``reward [H, B]``, ``terminated [H, B]``) from the replay buffer:

1. Targets, without gradient: ``z*_{t+1} = encode(obs_{t+1})`` and the TD target
   ``y_t = r_t + gamma (1 - terminated_t) Q^-(z*_{t+1}, a' ~ pi(z*_{t+1}))`` (target ensemble, min of
   two random heads). A time-out is not terminal and bootstraps from the true last observation.
2. World model: encode ``obs_0`` and unroll the dynamics with the data's actions. Per step ``t``,
   weighted ``rho ** t`` and averaged over the horizon:
   consistency ``||z_{t+1} - z*_{t+1}||^2``, reward and value soft cross-entropies over two-hot
   symlog targets (value averaged over all Q heads), termination binary cross-entropy.
   ``L = c1 L_consist + c2 L_reward + c3 L_value + c4 L_term`` trains encoder, dynamics, reward,
   termination and Q; the encoder at a lower learning rate.
3. Policy prior, on the detached unrolled latents: maximise ``Q(z, a ~ pi(z)) / S + beta H(pi)``
   with the Q weights frozen, where ``S`` is a running 5-95 % percentile range of Q that makes
   ``beta`` independent of the reward scale; again weighted ``rho ** t``.
   With demonstration windows ``bc`` and a weight ``bc_coef > 0`` (:mod:`locomimic.rl.demo_mixing`), the
   prior's loss adds ``bc_coef * MSE(tanh(mean(z)), demonstrated action)`` on their encoded states.
4. Polyak update of the target Q ensemble.

Under ``torchrun`` both gradients are averaged over the ranks before clipping, and the Q scale is
updated from the Q values of all ranks, so every rank takes the same step.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from locomimic.agents.tdmpc2.config import TdMpc2Cfg
from locomimic.agents.tdmpc2.math import soft_ce
from locomimic.agents.tdmpc2.world_model import WorldModel
from locomimic.rl import Window, distributed


class RunningScale(nn.Module):
    """Exponential moving average of the 5-95 % percentile range of a batch of values (at least 1)."""

    def __init__(self, tau: float):
        super().__init__()
        self.tau = tau
        self.register_buffer("value", torch.ones(()))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        lo, hi = torch.quantile(x.flatten().float(), torch.tensor([0.05, 0.95], device=x.device))
        self.value.lerp_((hi - lo).clamp(min=1.0), self.tau)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x / self.value


class TdMpc2Agent:
    """Optimizers and the update rule around a :class:`WorldModel`."""

    def __init__(self, model: WorldModel, cfg: TdMpc2Cfg):
        self.model = model
        self.cfg = cfg
        self.optim = torch.optim.Adam(
            [
                {"params": model.encoder_parameters(), "lr": cfg.lr * cfg.enc_lr_scale},
                {"params": model.model_parameters()},
            ],
            lr=cfg.lr,
        )
        self.pi_optim = torch.optim.Adam(model.pi_parameters(), lr=cfg.lr, eps=1e-5)
        self.q_scale = RunningScale(cfg.tau).to(next(model.parameters()).device)

    def state_dict(self) -> dict:
        return {"optim": self.optim.state_dict(), "pi_optim": self.pi_optim.state_dict(), "q_scale": self.q_scale.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.optim.load_state_dict(state["optim"])
        self.pi_optim.load_state_dict(state["pi_optim"])
        self.q_scale.load_state_dict(state["q_scale"])

    @torch.no_grad()
    def td_target(self, next_z: torch.Tensor, reward: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
        """``[H, B]`` TD targets from encoded next observations ``next_z`` ``[H, B, L]``."""
        next_action = self.model.pi(next_z)[1]
        next_q = self.model.Q(next_z, next_action, return_type="min", target=True)
        return reward + self.cfg.discount * (1 - terminated) * next_q

    def update(self, batch: Window, bc: Window | None = None, bc_coef: float = 0.0) -> dict[str, torch.Tensor]:
        """One gradient step (with the prior's behaviour-cloning term on ``bc`` when ``bc_coef > 0``);
        returns detached scalar tensors (no host sync)."""
        cfg, model = self.cfg, self.model
        obs, action, reward = batch.obs[cfg.obs_group], batch.action, batch.reward
        terminated = batch.terminated.float()
        horizon = action.shape[0]
        rho = cfg.rho ** torch.arange(horizon + 1, device=obs.device, dtype=obs.dtype)  # [H + 1]
        model.train()

        with torch.no_grad():
            next_z_target = model.encode(obs[1:])  # [H, B, L]
            td_target = self.td_target(next_z_target, reward, terminated)  # [H, B]

        # --- world model ---
        z = model.encode(obs[0])
        zs = [z]
        for t in range(horizon):
            z = model.next(z, action[t])
            zs.append(z)
        zs = torch.stack(zs)  # [H + 1, B, L]
        z_pred = zs[:-1]  # the latents the actions were taken in
        consistency = (zs[1:] - next_z_target).pow(2).mean(dim=(1, 2))  # [H]
        reward_ce = soft_ce(model.reward(z_pred, action), reward, cfg.vmin, cfg.vmax).mean(1)  # [H]
        value_ce = soft_ce(model.Q(z_pred, action, "all"), td_target.unsqueeze(0), cfg.vmin, cfg.vmax)  # [num_q, H, B]
        value_ce = value_ce.mean(dim=(0, 2))  # [H]
        term_bce = F.binary_cross_entropy_with_logits(
            model.termination(z_pred, action), terminated, reduction="none"
        ).mean(1)  # [H]
        w = rho[:horizon] / horizon
        consistency_loss, reward_loss = (consistency * w).sum(), (reward_ce * w).sum()
        value_loss, termination_loss = (value_ce * w).sum(), (term_bce * w).sum()
        total_loss = (
            cfg.consistency_coef * consistency_loss
            + cfg.reward_coef * reward_loss
            + cfg.value_coef * value_loss
            + cfg.termination_coef * termination_loss
        )
        self.optim.zero_grad(set_to_none=True)
        total_loss.backward()
        distributed.all_reduce_grads(model.encoder_parameters() + model.model_parameters())
        grad_norm = nn.utils.clip_grad_norm_(model.encoder_parameters() + model.model_parameters(), cfg.grad_clip_norm)
        self.optim.step()

        # --- policy prior ---
        zs = zs.detach()
        _, pi_action, log_prob = model.pi(zs)
        q = model.Q(zs, pi_action, return_type="avg", detach=True)  # [H + 1, B]
        self.q_scale.update(distributed.all_gather_cat(q[0].detach()))
        entropy = -log_prob
        pi_loss = (-(cfg.entropy_coef * entropy + self.q_scale(q)).mean(1) * rho).mean()
        bc_loss = None
        if bc is not None and bc_coef > 0.0:
            with torch.no_grad():
                z_bc = model.encode(bc.obs[cfg.obs_group][:-1])  # [H, b, L]: the states the actions were taken in
            bc_loss = (model.pi_mean(z_bc) - bc.action.clamp(-1.0, 1.0)).square().mean()
            pi_loss = pi_loss + bc_coef * bc_loss
        self.pi_optim.zero_grad(set_to_none=True)
        pi_loss.backward()
        distributed.all_reduce_grads(model.pi_parameters())
        pi_grad_norm = nn.utils.clip_grad_norm_(model.pi_parameters(), cfg.grad_clip_norm)
        self.pi_optim.step()

        model.soft_update_target_q(cfg.tau)
        extra = {} if bc_loss is None else {"loss/bc": bc_loss.detach()}
        return extra | {
            "loss/consistency": consistency_loss.detach(),
            "loss/reward": reward_loss.detach(),
            "loss/value": value_loss.detach(),
            "loss/termination": termination_loss.detach(),
            "loss/total": total_loss.detach(),
            "loss/pi": pi_loss.detach(),
            "model/grad_norm": grad_norm.detach(),
            "model/td_target": td_target.mean(),
            "pi/grad_norm": pi_grad_norm.detach(),
            "pi/entropy": entropy.mean().detach(),
            "pi/q_scale": self.q_scale.value.clone(),
        }
