"""BC-initialised PPO with an annealed imitation loss (the passive walker's curriculum, task-agnostic).

* :meth:`ImitationPpoRunner.load_bc` copies a behaviour-cloning policy (a module or its state dict: an
  ``obs_normalizer`` and an ``mlp`` laid out like rsl-rl's ``MLPModel``) into the actor, so iteration 0
  acts exactly as the BC policy does. Whoever trained it loads it (this module knows no task).
* :class:`ImitationPpo` adds ``beta(t) * MSE(actor mean, expert action)`` to PPO's loss, inside
  the same minibatch loss and optimizer step (one backward, one gradient clip). The expert's
  actions are an observation group of the env (``expert_group``, e.g. the walker's FSM targets):
  rsl-rl's rollout storage keeps every group of the observation, so each minibatch carries the
  expert's action for exactly the states it holds, labelled on the policy's own trajectories.
  The critic and actor read only their own groups (``obs_groups``), never the expert's.
* :class:`ImitationSchedule` anneals beta from ``coef`` to 0 (linear or exponential) over
  ``anneal_iterations`` with the project's one schedule (:class:`locomimic.rl.schedule.Anneal`, also the
  off-policy runners' demonstration schedules); with ``coef = 0`` and no BC checkpoint this is plain PPO
  from scratch.

Config: the PPO dict plus ``imitation: {coef, anneal_iterations, schedule, expert_group,
critic_warmup_iterations}`` (:class:`ImitationSchedule`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
from rsl_rl.algorithms import PPO
from torch import nn

from locomimic.agents.ppo.runner import PpoRunner
from locomimic.rl import Iteration
from locomimic.rl.schedule import Anneal


@dataclass(kw_only=True)
class ImitationSchedule:
    coef: float = 1.0
    """beta at iteration 0."""
    anneal_iterations: int = 50
    """beta is exactly 0 from this iteration on."""
    schedule: Literal["linear", "exponential"] = "linear"
    """linear: coef (1 - t / T); exponential: coef exp(-5 t / T) (1 % of coef left just before T)."""
    expert_group: str = "expert"
    """Observation group holding the expert's action for the observed state."""
    critic_warmup_iterations: int = 0
    """Iterations that train only the critic while the (BC-initialised) actor stays fixed: its
    first policy-gradient steps then follow advantages of a fitted critic, not of a random one."""

    def __post_init__(self) -> None:
        try:
            self.anneal()
        except ValueError as e:
            raise ValueError(f"imitation.{e} (coef, anneal_iterations, schedule)") from None

    def anneal(self) -> Anneal:
        """beta as the project's one annealed weight (:class:`locomimic.rl.schedule.Anneal`)."""
        return Anneal(self.coef, self.anneal_iterations, self.schedule)

    def beta(self, iteration: int) -> float:
        return self.anneal()(iteration)


class ImitationPpo(PPO):
    """rsl-rl's PPO (feed-forward actor and critic) with ``imitation_coef * MSE(mean, expert)`` in its loss."""

    def __init__(self, *args, expert_group: str = "expert", **kwargs):
        super().__init__(*args, **kwargs)
        unsupported = self.rnd or self.symmetry or self.is_multi_gpu or self.use_mixed_precision
        if self.actor.is_recurrent or self.critic.is_recurrent or unsupported:
            raise ValueError("ImitationPpo supports feed-forward models on one device (no RND, symmetry, mixed precision)")
        self.expert_group = expert_group
        self.imitation_coef = 0.0
        """beta of the current update; the runner sets it from its schedule."""
        self.update_actor = True
        """False during critic warm-up: the loss is the value loss alone."""

    def update(self) -> dict[str, float]:
        sums = dict.fromkeys(("value", "surrogate", "entropy", "imitation"), 0.0)
        batches = self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)
        for batch in batches:
            self.actor(batch.observations, stochastic_output=True)
            log_prob = self.actor.get_output_log_prob(batch.actions)
            params = self.actor.output_distribution_params
            entropy = self.actor.output_entropy.mean()
            values = self.critic(batch.observations)
            if self.desired_kl is not None and self.schedule == "adaptive":
                self._adapt_learning_rate(batch.old_distribution_params, params)

            advantages = batch.advantages.squeeze(-1)
            if self.normalize_advantage_per_mini_batch:
                advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
            ratio = torch.exp(log_prob - batch.old_actions_log_prob.squeeze(-1))
            clipped = ratio.clamp(1.0 - self.clip_param, 1.0 + self.clip_param)
            surrogate = torch.max(-advantages * ratio, -advantages * clipped).mean()
            if self.use_clipped_value_loss:
                v_clipped = batch.values + (values - batch.values).clamp(-self.clip_param, self.clip_param)
                value_loss = torch.max((values - batch.returns).square(), (v_clipped - batch.returns).square()).mean()
            else:
                value_loss = (values - batch.returns).square().mean()
            imitation = (self.actor.output_mean - batch.observations[self.expert_group]).square().mean()

            loss = self.value_loss_coef * value_loss
            if self.update_actor:
                loss = loss + surrogate - self.entropy_coef * entropy + self.imitation_coef * imitation
            self.optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
            self.optimizer.step()
            for key, v in zip(sums, (value_loss, surrogate, entropy, imitation)):
                sums[key] += float(v.detach())

        obs = self.storage.observations.flatten(0, 1)
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        self.storage.clear()
        n = self.num_learning_epochs * self.num_mini_batches
        return {k: v / n for k, v in sums.items()}

    def _adapt_learning_rate(self, old_params, new_params) -> None:
        with torch.inference_mode():
            kl = self.actor.get_kl_divergence(old_params, new_params).mean()
            if kl > self.desired_kl * 2.0:
                self.learning_rate = max(1e-5, self.learning_rate / 1.5)
            elif 0.0 < kl < self.desired_kl / 2.0:
                self.learning_rate = min(1e-2, self.learning_rate * 1.5)
            for group in self.optimizer.param_groups:
                group["lr"] = self.learning_rate


class ImitationPpoRunner(PpoRunner):
    """:class:`PpoRunner` with :class:`ImitationPpo`, a beta schedule and BC initialisation.

    ``bc_policy`` (see :meth:`load_bc`) seeds the actor; ``on_iteration(runner, iteration)``, when given,
    runs before every iteration (e.g. to start a ride-along evaluation of the current policy).
    """

    def __init__(self, env, cfg: dict, log_dir: str | Path | None = None, device: str = "cpu",
                 logger_backend: str = "tensorboard", bc_policy: nn.Module | Mapping[str, torch.Tensor] | None = None,
                 on_iteration=None):  # fmt: skip
        cfg = copy.deepcopy(cfg)
        self.schedule = ImitationSchedule(**cfg.pop("imitation", {}))
        cfg["algorithm"] = {**cfg["algorithm"], "class_name": f"{__name__}:ImitationPpo",
                            "expert_group": self.schedule.expert_group}  # fmt: skip
        super().__init__(env, cfg, log_dir, device, logger_backend)
        self.on_iteration = on_iteration
        self.timings: list[dict] = []
        """Per iteration: beta, mean action std, collect and learn seconds."""
        if bc_policy is not None:
            self.load_bc(bc_policy)

    def load_bc(self, bc_policy: nn.Module | Mapping[str, torch.Tensor], freeze_normalizer: bool = True) -> None:
        """Copy a BC policy into the actor, so that it acts exactly as the BC policy does.

        ``bc_policy`` is a module, or its state dict, laid out like rsl-rl's ``MLPModel`` actor: an
        ``obs_normalizer`` (``EmpiricalNormalization``) and an ``mlp`` (``rsl_rl.modules.MLP``).
        ``freeze_normalizer`` keeps the demos' statistics (``until`` = their count): otherwise the
        first rollouts, where the still-clumsy policy falls, would re-scale the inputs the BC
        weights were fitted to.
        """
        state = bc_policy.state_dict() if isinstance(bc_policy, nn.Module) else bc_policy
        parts = {name: {k[len(name) + 1:]: v for k, v in state.items() if k.startswith(f"{name}.")}
                 for name in ("obs_normalizer", "mlp")}
        actor = self.alg.get_policy()
        if not actor.obs_normalization:
            raise ValueError("load_bc: the actor needs obs_normalization: true to take the BC normaliser")
        try:
            actor.obs_normalizer.load_state_dict(parts["obs_normalizer"])
            actor.mlp.load_state_dict(parts["mlp"])
        except RuntimeError as e:
            raise ValueError(f"load_bc: the BC policy does not match the actor (hidden_dims, activation): {e}") from e
        if freeze_normalizer:
            actor.obs_normalizer.until = int(actor.obs_normalizer.count)

    def _iteration(self, step: Iteration) -> None:
        """One PPO iteration with beta from the schedule (the actor frozen during the critic's warm-up)."""
        it = step.index
        self.alg.imitation_coef = self.schedule.beta(it)
        self.alg.update_actor = it >= self.schedule.critic_warmup_iterations
        if self.on_iteration is not None:
            self.on_iteration(self, it)
        super()._iteration(step)
        std = float(self.alg.get_policy().output_std.detach().mean())
        self.timings.append({"iteration": it, "beta": self.alg.imitation_coef, "action_std": std, **self.last_timing})
