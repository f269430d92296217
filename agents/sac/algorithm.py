"""SAC and MeanSAC: the losses as pure functions, and :class:`Sac`, which owns networks and optimizers.

Critic target (report Algorithm 2 line 10, and eq. 4 for MeanSAC)::

    y = r + gamma * (1 - terminated) * (Q'(s', a') - alpha * log pi(a' | s')),   a' ~ pi(. | s')

with ``Q'`` the minimum of the two target critics (SAC) or their mean (MeanSAC). Only ``terminated``
stops the bootstrap: a transition cut by the time limit (``truncated``) still bootstraps from the true
next observation. The actor minimises ``alpha * log pi(a|s) - Q(s, a)`` with the same min / mean
(eq. 5), and alpha follows ``-(log alpha * (log pi + target_entropy)).mean()``. With demonstrations the
actor loss adds ``beta(t) MSE(tanh(mean), demonstrated action)`` (:mod:`locomimic.rl.demo_mixing`).

Under ``torchrun`` every gradient is averaged over the ranks before clipping and stepping, and the
observation normaliser (:mod:`locomimic.rl.normalizer`) pools its batch statistics over the ranks, so all
ranks hold the same state.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torch import nn

from locomimic.agents.sac.config import SacCfg
from locomimic.agents.sac.networks import Actor, CriticEnsemble, make_target
from locomimic.rl import Transition, distributed
from locomimic.rl.normalizer import obs_normalizer, update_obs_normalizer


def reduce_q(q: torch.Tensor, mean_q: bool) -> torch.Tensor:
    """Combine the ensemble ``[E, B] -> [B]``: mean (MeanSAC) or minimum (clipped double-Q)."""
    return q.mean(0) if mean_q else q.min(0).values


def critic_target(
    reward: torch.Tensor,
    next_q: torch.Tensor,
    next_log_prob: torch.Tensor,
    terminated: torch.Tensor,
    alpha: torch.Tensor | float,
    gamma: float,
    mean_q: bool,
) -> torch.Tensor:
    """Scalar soft TD target ``[B]`` from target-critic values ``next_q [E, B]`` at ``(s', a')``."""
    soft_value = reduce_q(next_q, mean_q) - alpha * next_log_prob
    return reward + gamma * (~terminated).to(reward.dtype) * soft_value


def project_categorical(probs: torch.Tensor, target_atoms: torch.Tensor, atoms: torch.Tensor) -> torch.Tensor:
    """Project a distribution with mass ``probs [B, K]`` at ``target_atoms [B, K]`` onto the fixed
    evenly spaced ``atoms [K]`` (C51). Locations outside the support are clamped to its ends; each
    mass is split between the two neighbouring atoms in proportion to closeness, so total mass and
    (inside the support) the mean are preserved.
    """
    num_atoms = atoms.shape[0]
    v_min, v_max = atoms[0], atoms[-1]
    delta = (v_max - v_min) / (num_atoms - 1)
    b = (target_atoms.clamp(v_min, v_max) - v_min) / delta  # fractional atom index in [0, K-1]
    lower = b.floor().clamp(0, num_atoms - 1)
    upper = (lower + 1).clamp(max=num_atoms - 1)
    upper_weight = b - lower  # 0 when b sits exactly on an atom, so all mass goes to ``lower``
    out = torch.zeros_like(probs)
    out.scatter_add_(-1, lower.long(), probs * (1 - upper_weight))
    out.scatter_add_(-1, upper.long(), probs * upper_weight)
    return out


def categorical_target(
    reward: torch.Tensor,
    next_logits: torch.Tensor,
    atoms: torch.Tensor,
    next_log_prob: torch.Tensor,
    terminated: torch.Tensor,
    alpha: torch.Tensor | float,
    gamma: float,
    mean_q: bool,
) -> torch.Tensor:
    """Distributional soft TD target: probabilities ``[B, K]`` on ``atoms`` from ``next_logits [E, B, K]``.

    MeanSAC averages the members' distributions (whose mean is the mean of their Q values); SAC takes,
    per sample, the distribution of the member with the lower Q. Either way, each atom ``z`` moves to
    ``r + gamma * (1 - terminated) * (z - alpha * log pi)`` and the result is projected back.
    """
    next_probs = next_logits.softmax(-1)  # [E, B, K]
    if mean_q:
        probs = next_probs.mean(0)
    else:
        lowest = (next_probs * atoms).sum(-1).argmin(0)  # [B]
        probs = next_probs.gather(0, lowest.view(1, -1, 1).expand(1, *next_probs.shape[1:])).squeeze(0)
    discount = gamma * (~terminated).to(reward.dtype)
    shifted = atoms - (alpha * next_log_prob).unsqueeze(-1)  # [B, K]
    target_atoms = reward.unsqueeze(-1) + discount.unsqueeze(-1) * shifted
    return project_categorical(probs, target_atoms, atoms)


def actor_loss(log_prob: torch.Tensor, q: torch.Tensor, alpha: torch.Tensor | float, mean_q: bool) -> torch.Tensor:
    """``mean(alpha * log pi(a|s) - Q(s, a))`` with ``q [E, B]`` combined by min or mean."""
    return (alpha * log_prob - reduce_q(q, mean_q)).mean()


def alpha_loss(log_alpha: torch.Tensor, log_prob: torch.Tensor, target_entropy: float) -> torch.Tensor:
    """Temperature loss: its gradient raises alpha while the entropy ``-log pi`` is below the target."""
    return -(log_alpha * (log_prob + target_entropy).detach()).mean()


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging ``target <- (1 - tau) * target + tau * source``."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


class Sac(nn.Module):
    """Actor, twin critics with targets, temperature, observation normalisers and their optimizers."""

    def __init__(self, cfg: SacCfg, obs_dims: dict[str, int], num_actions: int, critic_group: str):
        super().__init__()
        self.cfg = cfg
        self.actor_group, self.critic_group = cfg.actor_obs_group, critic_group
        actor_dim, critic_dim = obs_dims[self.actor_group], obs_dims[critic_group]
        self.actor_normalizer = obs_normalizer(actor_dim, cfg.normalize_obs)
        # One normaliser when both read the same group, so its statistics are counted once.
        shared = critic_group == self.actor_group
        self.critic_normalizer = self.actor_normalizer if shared else obs_normalizer(critic_dim, cfg.normalize_obs)

        self.actor = Actor(actor_dim, num_actions, cfg.actor_hidden_dims, cfg.log_std_min, cfg.log_std_max)
        self.critic = CriticEnsemble(
            critic_dim,
            num_actions,
            cfg.critic_hidden_dims,
            layer_norm=cfg.layer_norm,
            num_atoms=cfg.num_atoms if cfg.distributional else None,
            v_min=cfg.v_min,
            v_max=cfg.v_max,
        )
        self.critic_target = make_target(self.critic)
        self.log_alpha = nn.Parameter(torch.tensor(cfg.alpha_init).log(), requires_grad=cfg.learn_alpha)
        self.target_entropy = -cfg.target_entropy_ratio * num_actions

        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr) if cfg.learn_alpha else None
        self.num_critic_updates = 0

    # --- observations ---
    def actor_obs(self, obs: TensorDict) -> torch.Tensor:
        return self.actor_normalizer(obs[self.actor_group])

    def critic_obs(self, obs: TensorDict) -> torch.Tensor:
        return self.critic_normalizer(obs[self.critic_group])

    @torch.no_grad()
    def observe(self, obs: TensorDict) -> None:
        """Update the running observation statistics with a batch of collected observations."""
        groups = {self.actor_group: self.actor_normalizer, self.critic_group: self.critic_normalizer}
        for group, norm in groups.items():  # a single entry when both read the same group
            update_obs_normalizer(norm, obs[group])

    @torch.no_grad()
    def act(
        self, obs: TensorDict, deterministic: bool = True, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        x = self.actor_obs(obs)
        return self.actor.deterministic(x) if deterministic else self.actor.sample(x, generator)[0]

    # --- updates ---
    def _clip(self, module: nn.Module) -> None:
        if self.cfg.max_grad_norm is not None:
            nn.utils.clip_grad_norm_(module.parameters(), self.cfg.max_grad_norm)

    @torch.no_grad()
    def td_target(self, batch: Transition, generator: torch.Generator | None = None) -> torch.Tensor:
        """Soft TD target of ``batch``: values ``[B]``, or atom probabilities ``[B, K]`` if distributional."""
        cfg = self.cfg
        alpha = self.log_alpha.detach().exp()
        next_action, next_log_prob = self.actor.sample(self.actor_obs(batch.next_obs), generator)
        next_critic_obs = self.critic_obs(batch.next_obs)
        args = (next_log_prob, batch.terminated, alpha, cfg.gamma, cfg.mean_q)
        if cfg.distributional:
            next_logits = self.critic_target(next_critic_obs, next_action)
            return categorical_target(batch.reward, next_logits, self.critic.atoms, *args)
        return critic_target(batch.reward, self.critic_target.q(next_critic_obs, next_action), *args)

    def update_critic(self, batch: Transition, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        target = self.td_target(batch, generator)
        critic_obs = self.critic_obs(batch.obs)
        out = self.critic(critic_obs, batch.action)  # [E, B, 1] or [E, B, K]
        if cfg.distributional:
            loss = -(target * out.log_softmax(-1)).sum(-1).mean(-1).sum()
            q = (out.softmax(-1) * self.critic.atoms).sum(-1)
            target_mean = (target * self.critic.atoms).sum(-1)
        else:
            q = out.squeeze(-1)
            loss = (q - target).square().mean(-1).sum()
            target_mean = target
        self.critic_optimizer.zero_grad(set_to_none=True)
        loss.backward()
        distributed.all_reduce_grads(self.critic.parameters())
        self._clip(self.critic)
        self.critic_optimizer.step()
        soft_update(self.critic_target, self.critic, cfg.tau)
        self.num_critic_updates += 1
        return {"loss/critic": loss.detach(), "q/mean": q.detach().mean(), "q/target_mean": target_mean.mean()}

    def update_actor(self, batch: Transition, generator: torch.Generator | None = None, bc: Transition | None = None,
                     bc_coef: float = 0.0) -> dict[str, torch.Tensor]:
        """One actor step; with demonstration rows ``bc`` and ``bc_coef > 0`` the loss adds
        ``bc_coef * MSE(tanh(mean), demonstrated action)`` (:mod:`locomimic.rl.demo_mixing`)."""
        alpha = self.log_alpha.detach().exp()
        action, log_prob = self.actor.sample(self.actor_obs(batch.obs), generator)
        self.critic.requires_grad_(False)  # the actor loss moves the actor only
        q = self.critic.q(self.critic_obs(batch.obs), action)
        self.critic.requires_grad_(True)
        loss = actor_loss(log_prob, q, alpha, self.cfg.mean_q)
        bc_loss = None
        if bc is not None and bc_coef > 0.0:
            bc_loss = (self.actor.deterministic(self.actor_obs(bc.obs)) - bc.action.clamp(-1.0, 1.0)).square().mean()
            loss = loss + bc_coef * bc_loss
        self.actor_optimizer.zero_grad(set_to_none=True)
        loss.backward()
        distributed.all_reduce_grads(self.actor.parameters())
        self._clip(self.actor)
        self.actor_optimizer.step()
        metrics = {"loss/actor": loss.detach(), "policy/entropy": -log_prob.detach().mean()}
        if bc_loss is not None:
            metrics["loss/bc"] = bc_loss.detach()
        if self.alpha_optimizer is not None:
            a_loss = alpha_loss(self.log_alpha, log_prob, self.target_entropy)
            self.alpha_optimizer.zero_grad(set_to_none=True)
            a_loss.backward()
            distributed.all_reduce_grads([self.log_alpha])
            self.alpha_optimizer.step()
            metrics["loss/alpha"] = a_loss.detach()
        metrics["policy/alpha"] = self.log_alpha.detach().exp()
        return metrics

    def update(self, batch: Transition, generator: torch.Generator | None = None, bc: Transition | None = None,
               bc_coef: float = 0.0) -> dict[str, torch.Tensor]:
        """One critic step; one actor (and alpha) step every ``policy_frequency`` critic steps (with the
        behaviour-cloning term on ``bc`` when ``bc_coef > 0``)."""
        metrics = self.update_critic(batch, generator)
        if self.num_critic_updates % self.cfg.policy_frequency == 0:
            metrics |= self.update_actor(batch, generator, bc, bc_coef)
        return metrics

    # --- checkpoints ---
    def training_state(self) -> dict:
        state = {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "actor_normalizer": self.actor_normalizer.state_dict(),
            "critic_normalizer": self.critic_normalizer.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "num_critic_updates": self.num_critic_updates,
        }
        if self.alpha_optimizer is not None:
            state["alpha_optimizer"] = self.alpha_optimizer.state_dict()
        return state

    def load_training_state(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_target.load_state_dict(state["critic_target"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.actor_normalizer.load_state_dict(state["actor_normalizer"])
        self.critic_normalizer.load_state_dict(state["critic_normalizer"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        if self.alpha_optimizer is not None:
            self.alpha_optimizer.load_state_dict(state["alpha_optimizer"])
        self.num_critic_updates = state["num_critic_updates"]
