"""TD-MPC2 training loop: plan, step every env once, store, then ``updates_per_collect`` updates.

One iteration is one batched env step of all envs (Algorithm 3 of the report). The first
``seed_iterations`` iterations of a fresh run act uniformly at random. Updates start once the
buffer holds ``max(seed_iterations, horizon)`` steps per env, in a fresh and in a resumed run alike.

Checkpoints (``model_<iteration>.pt``) hold the world model (target Q and obs normaliser
included), both optimizers, the Q scale and the iteration. The replay buffer is *not* saved:
a resumed run refills it (planning with the restored model) before updating again.

With ``demos.source`` set (:class:`~locomimic.rl.demo_config.DemosCfg`) the demonstrations are read (or a
policy is rolled out in ``env``) when training starts, written into the replay buffer, and the world
model and prior take ``demos.pretrain_updates`` updates on them alone before the first env step; then
every update draws its annealed share of windows from them and weighs the prior's behaviour-cloning term
by its annealed beta (:mod:`locomimic.rl.demo_mixing`). A resumed run re-fills but does not pre-train again.

Under ``torchrun`` each rank plans in its own envs with its own seed into its own buffer; :meth:`learn`
starts every rank from rank 0's model, the observation normaliser pools the states of all ranks, and
:class:`TdMpc2Agent` averages the gradients, so the model stays identical on every rank.
Only rank 0 prints, logs and checkpoints.
"""

from __future__ import annotations

import contextlib
import copy
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict
from torch import nn

from locomimic.agents.tdmpc2.agent import TdMpc2Agent
from locomimic.agents.tdmpc2.config import TdMpc2Cfg
from locomimic.agents.tdmpc2.planner import MppiPlanner
from locomimic.agents.tdmpc2.world_model import WorldModel
from locomimic.export import export_policy
from locomimic.rl import (
    Collector,
    MetricLogger,
    ReplayBuffer,
    distributed,
    load_checkpoint,
    save_checkpoint,
    training_iterations,
)
from locomimic.rl.checkpoint import signature
from locomimic.rl.demo_mixing import DemoMixer, load_demos
from locomimic.rl.normalizer import update_obs_normalizer


class _PriorPolicy(nn.Module):
    """Raw state -> ``tanh`` of the policy prior's mean: the deployable actor (normaliser inside)."""

    def __init__(self, model: WorldModel):
        super().__init__()
        self.model = model

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.model.pi_mean(self.model.encode(obs))


class TdMpc2Runner:
    """Satisfies :class:`locomimic.rl.Runner` for single-task TD-MPC2 (report section 2.3, Appendix E)."""

    def __init__(
        self,
        env,
        cfg: TdMpc2Cfg | dict,
        log_dir: str | Path | None = None,
        device: str | torch.device = "cpu",
        logger_backend: Literal["tensorboard", "wandb", "none"] = "tensorboard",
        project: str = "locomimic",
    ):
        self.cfg = cfg if isinstance(cfg, TdMpc2Cfg) else TdMpc2Cfg.from_dict(cfg)
        cfg = self.cfg
        if cfg.obs_group not in env.observation_dims:
            raise KeyError(
                f"TdMpc2Cfg.obs_group: the env has no observation group {cfg.obs_group!r}; "
                f"it has {sorted(env.observation_dims)}"
            )
        self.env = env
        self.device = torch.device(device)
        self.log_dir = Path(log_dir) if log_dir is not None and distributed.is_main_process() else None
        self.logger_backend = logger_backend
        self.project = project
        self.num_envs, self.num_actions = env.num_envs, env.num_actions
        torch.manual_seed(distributed.rank_seed(cfg.seed))
        obs_dim = env.observation_dims[cfg.obs_group]
        self.model = WorldModel(cfg, obs_dim, self.num_actions).to(self.device)
        self.agent = TdMpc2Agent(self.model, cfg)
        self.planner = MppiPlanner(cfg, self.num_envs, self.num_actions, self.device)
        self._buffer_capacity_per_env = cfg.buffer_size // self.num_envs
        if self._buffer_capacity_per_env < cfg.horizon:
            raise ValueError(
                f"TdMpc2Cfg.buffer_size: {cfg.buffer_size} over {self.num_envs} envs leaves fewer than "
                f"horizon={cfg.horizon} steps per env; expected at least {cfg.horizon * self.num_envs}"
            )
        self.buffer: ReplayBuffer | None = None  # allocated by training: playing needs no replay memory
        self.current_iteration = 0
        self._collector: Collector | None = None  # created when training starts (it resets the env)
        self._logger: MetricLogger | None = None
        self._resumed_s = 0.0  # training time before this process, from the loaded checkpoint
        self._resumed_at: int | None = None  # the iteration of the loaded checkpoint
        self._act_planner: MppiPlanner | None = None  # warm starts of ``act``, apart from training's
        self._buffer_ready = False
        self.demos: DemoMixer | None = None
        """The demonstrations and their schedules, once training starts; None without ``demos.source``."""
        self.num_updates = 0
        """Gradient updates taken (pre-training apart): the demonstration schedules' clock, checkpointed."""
        explore = torch.zeros(self.num_envs, 1, device=self.device)
        explore[: min(cfg.explore_envs, self.num_envs)] = cfg.explore_noise
        self._explore_scale = explore  # [num_envs, 1]: half-width of the uniform action noise per env

    # --- acting ---
    @contextlib.contextmanager
    def _eval_mode(self) -> Iterator[None]:
        was_training = self.model.training
        self.model.eval()
        try:
            with torch.no_grad():
                yield
        finally:
            self.model.train(was_training)

    def _policy(self, state: torch.Tensor, planner: MppiPlanner, deterministic: bool) -> torch.Tensor:
        with self._eval_mode():
            z = self.model.encode(state)
            if self.cfg.plan:
                return planner.plan(self.model, z, deterministic=deterministic)
            mean, sample, _ = self.model.pi(z)
            return mean if deterministic else sample

    def act(self, obs: TensorDict, deterministic: bool = True) -> torch.Tensor:
        """Actions ``[batch, A]``: MPPI (or the prior's mean / a sample when ``plan`` is False).

        ``act`` keeps its own warm starts, one per row of the batch; it cannot see env resets,
        so a new episode starts from the shifted old plan (MPPI re-optimises it within a step).
        """
        state = obs[self.cfg.obs_group].to(self.device)
        if self._act_planner is None or self._act_planner.num_envs != state.shape[0]:
            self._act_planner = MppiPlanner(self.cfg, state.shape[0], self.num_actions, self.device)
        return self._policy(state, self._act_planner, deterministic)

    def _collect_action(self, state: torch.Tensor) -> torch.Tensor:
        if self.current_iteration < self.cfg.seed_iterations:
            return torch.rand(self.num_envs, self.num_actions, device=self.device) * 2 - 1
        action = self._policy(state, self.planner, deterministic=False)
        noise = (torch.rand_like(action) * 2 - 1) * self._explore_scale
        return (action + noise).clamp(-1, 1)

    # --- training ---
    def prepare(self) -> None:
        """The collector, the replay buffer and the logger, the first time training needs them (and the
        demonstrations, read or rolled out before the collector resets the env, and the pre-training on
        them). ``collect``, ``update`` and ``learn`` call it; call it first to look at the pre-trained model."""
        if self._collector is None and self.cfg.demos.enabled:
            self._make_buffer()
            group = self.cfg.obs_group
            self.demos = load_demos(self.cfg.demos, self.env, [group], self.buffer, self.cfg.batch_size, self.device,
                                    horizon=self.cfg.horizon, who="TdMpc2Runner",
                                    observe=lambda obs: update_obs_normalizer(self.model.obs_normalizer, obs[group]))
        if self._collector is None:
            self._collector = Collector(self.env)
        if self.buffer is None:
            self._make_buffer()
        if self._logger is None:
            self._logger = MetricLogger(self.log_dir, backend=self.logger_backend, config=self.cfg.to_dict(),
                                        project=self.project)
            if self._resumed_at is not None:
                self._logger.resume(self._resumed_at, self._resumed_s)
            if self.demos is not None and self.current_iteration == 0 and self.cfg.demos.pretrain_updates:
                self._pretrain(self.cfg.demos.pretrain_updates)

    def _make_buffer(self) -> None:
        dims = {self.cfg.obs_group: self.model.obs_dim}
        self.buffer = ReplayBuffer(self._buffer_capacity_per_env, self.num_envs, dims, self.num_actions,
                                   self.device, horizon=self.cfg.horizon)

    def _pretrain(self, num_updates: int) -> dict[str, float]:
        """``num_updates`` updates on demonstration windows alone, beta at its update-0 value; the means of
        the last tenth of them, printed."""
        beta = self.demos.beta(0)
        tail: dict[str, list[torch.Tensor]] = {}
        for i in range(num_updates):
            windows = self.demos.store.sample_windows(self.cfg.batch_size)
            metrics = self.agent.update(windows, windows if beta > 0 else None, beta)
            if i >= num_updates - max(1, num_updates // 10):
                for k, v in metrics.items():
                    tail.setdefault(k, []).append(v)
        means = {k: float(torch.stack(v).mean()) for k, v in tail.items()}
        if distributed.is_main_process():
            shown = ", ".join(f"{k} {means[k]:.3g}" for k in ("loss/consistency", "loss/reward", "loss/value", "loss/bc")
                              if k in means)  # fmt: skip
            print(f"[TdMpc2Runner] pre-trained on demonstrations for {num_updates} updates: {shown}", flush=True)
        return means

    def _can_update(self) -> bool:
        if not self._buffer_ready:
            enough = self.buffer.steps_per_env >= max(self.cfg.seed_iterations, self.cfg.horizon)
            self._buffer_ready = enough and self.buffer.num_windows() > 0
        return self._buffer_ready and self.cfg.updates_per_collect > 0

    def first_update_iteration(self, done: int) -> int | None:
        """The earliest iteration (counted from 1, as the console does) that can update, after ``done``
        iterations without an update: as far as the buffer's length decides it (one step per env each
        iteration; updates also need a ``horizon``-step window within one episode). ``None`` when
        ``updates_per_collect=0``."""
        if self.cfg.updates_per_collect == 0:
            return None
        need = max(self.cfg.seed_iterations, self.cfg.horizon)
        return done + max(1, need - self.buffer.steps_per_env)

    def _no_update_note(self, done: int) -> str:
        first = self.first_update_iteration(done)
        if first is None:
            return "no update: updates_per_collect=0"
        return f"no update yet (seed_iterations={self.cfg.seed_iterations}): the first at it {first}"

    def _untrained_message(self, ran: int) -> str:
        """What a ``learn`` call of ``ran`` iterations without a single gradient step says at its end."""
        cfg, done = self.cfg, self.current_iteration
        first = self.first_update_iteration(done)
        head = (f"[TdMpc2Runner] ended at iteration {done} before its first update: these {ran} iterations "
                f"trained nothing")
        if first is None:
            return f"{head} (agent.updates_per_collect=0)."
        need = max(cfg.seed_iterations, cfg.horizon)
        return (f"{head}. Updates start once the replay buffer holds max(seed_iterations={cfg.seed_iterations}, "
                f"horizon={cfg.horizon}) = {need} steps per env (it holds {self.buffer.steps_per_env}), at iteration "
                f"{first}: run more iterations or lower agent.seed_iterations.")

    def collect(self) -> None:
        """One iteration's experience: plan (or act at random during ``seed_iterations``) in every env,
        step them once and store the transitions."""
        self.prepare()
        self._collect(timed=False)

    def _collect(self, timed: bool) -> float:
        """:meth:`collect`; returns the acting (planning) time in ms, measured with device syncs only when ``timed``."""
        state = self._collector.obs[self.cfg.obs_group].to(self.device)
        update_obs_normalizer(self.model.obs_normalizer, state)  # pooled over the ranks: the same on every rank
        t0 = self._clock(timed)
        action = self._collect_action(state)
        act_ms = (self._clock(timed) - t0) * 1e3
        tr = self._collector.step(action.to(self.env.device))
        self.buffer.add(tr)
        self.planner.reset((tr.terminated | tr.truncated).to(self.device))  # new episodes: no warm start
        return act_ms

    def update(self) -> dict[str, torch.Tensor]:
        """One iteration's ``updates_per_collect`` gradient steps, once the buffer is ready; their mean
        metrics as device scalars (no host sync)."""
        self.prepare()
        sums: dict[str, torch.Tensor] = {}
        if not self._can_update():
            return sums
        for _ in range(self.cfg.updates_per_collect):
            if self.demos is None:
                metrics = self.agent.update(self.buffer.sample_windows(self.cfg.batch_size))
            else:
                u = self.num_updates
                batch, bc, beta = self.demos.sample_windows(u, self.buffer)
                metrics = self.agent.update(batch, bc, beta)
            self.num_updates += 1
            for k, v in metrics.items():
                sums[k] = sums[k] + v if k in sums else v
        return {k: v / self.cfg.updates_per_collect for k, v in sums.items()}

    def learn(self, num_iterations: int, deadline: float | None = None) -> None:
        """Every ``log_interval`` iterations, one iteration is timed with device syncs (planning and
        update latency); the other metrics are means over the window since the last log."""
        cfg = self.cfg
        self.prepare()
        distributed.broadcast_module(self.model)
        distributed.broadcast_module(self.agent.q_scale)
        sums: dict[str, torch.Tensor] = {}
        updated_iters, window_iters, window_start = 0, 0, time.perf_counter()
        ran, updated = 0, False
        for step in training_iterations(self, num_iterations, deadline, cfg.log_interval, cfg.save_interval):
            timed = step.log_due
            t0 = self._clock(timed)
            act_ms = self._collect(timed)
            t1 = self._clock(timed)
            step_metrics = self.update()
            t2 = self._clock(timed)
            for k, v in step_metrics.items():
                sums[k] = sums[k] + v if k in sums else v
            updated_iters += bool(step_metrics)
            window_iters += 1
            ran, updated = ran + 1, updated or bool(step_metrics)
            if not timed:
                continue
            means = torch.stack(list(sums.values())).div(updated_iters).tolist() if sums else []  # one host sync
            metrics = dict(zip(sums.keys(), means))
            if self.demos is not None and updated_iters:  # the schedules over the window's updates (host floats)
                metrics |= self.demos.metrics(range(self.num_updates - updated_iters * cfg.updates_per_collect,
                                                    self.num_updates))
            metrics.update(self._collector.stats.pop())
            metrics["perf/steps_per_s"] = window_iters * self.num_envs / (time.perf_counter() - window_start)
            metrics["perf/collect_ms"] = (t1 - t0) * 1e3  # planning + env step + buffer write
            if step.index >= cfg.seed_iterations:  # planned, not the random actions of the seed phase
                metrics["perf/plan_ms"] = act_ms
            if step_metrics:
                metrics["perf/updates_per_s"] = cfg.updates_per_collect / (t2 - t1)
            metrics["buffer/steps_per_env"] = float(self.buffer.steps_per_env)
            self._logger.log(metrics, step.index + 1)
            if distributed.is_main_process():
                note = None if updated_iters else self._no_update_note(step.index + 1)
                self._logger.progress(step.index, step.end, metrics, note=note)
            sums, updated_iters, window_iters, window_start = {}, 0, 0, time.perf_counter()
        if ran and not updated and distributed.is_main_process():
            print(self._untrained_message(ran), flush=True)

    def _elapsed_s(self) -> float:
        """Training time of the run so far (earlier processes included)."""
        return self._logger.elapsed_s if self._logger is not None else self._resumed_s

    def close(self) -> None:
        """Flush and close the metric logger."""
        if self._logger is not None:
            self._logger.close()
            self._logger = None

    def _clock(self, sync: bool) -> float:
        if sync and self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        return time.perf_counter()

    # --- persistence ---
    def save(self, path: str | Path) -> None:
        save_checkpoint(
            {
                "model": self.model.state_dict(),
                "agent": self.agent.state_dict(),
                "iteration": self.current_iteration,
                "num_updates": self.num_updates,
                "elapsed_s": self._elapsed_s(),
                "cfg": self.cfg.to_dict(),
            },
            path,
            sig=signature("tdmpc2", self.env),
        )

    def load(self, path: str | Path) -> None:
        state = load_checkpoint(path, map_location=self.device, kind="locomimic TD-MPC2",
                                required=("iteration", "model", "agent"), sig=signature("tdmpc2", self.env))
        try:
            self.model.load_state_dict(state["model"])
        except RuntimeError as e:
            raise ValueError(f"checkpoint {path} does not fit this TdMpc2Cfg / env (network shapes differ): {e}") from e
        self.agent.load_state_dict(state["agent"])
        self.current_iteration = int(state["iteration"])
        self.num_updates = int(state.get("num_updates", 0))  # checkpoints before demonstrations lack it
        self._resumed_s = float(state.get("elapsed_s", 0.0))
        self._resumed_at = self.current_iteration
        if self._logger is not None:
            self._logger.resume(self._resumed_at, self._resumed_s)
        self.planner.reset()
        self._act_planner = None
        self._buffer_ready = False

    def frozen_policy(self) -> nn.Module:
        """A CPU copy of the policy prior's mean action (normaliser and encoder inside), ``obs [B, D] ->
        actions [B, A]`` on the ``obs_group`` (what ONNX exports): a snapshot that later updates leave alone."""
        return _PriorPolicy(copy.deepcopy(self.model).cpu()).eval()

    def export_onnx(self, path: str | Path, metadata: dict | None = None, atol: float = 1e-5) -> float:
        """Write the policy prior's mean action (normaliser and encoder inside) to ONNX, input ``obs``
        ``[batch, obs_dim]``, output ``actions``; check it with onnxruntime and return the max error
        (raises above ``atol``). Planning is not exported: a deployed TD-MPC2 acts with its prior."""
        policy = self.frozen_policy()
        probe = None if self._collector is None else self._collector.obs[self.cfg.obs_group][:64]
        return export_policy(policy, self.model.obs_dim, path, env=self.env, metadata=metadata, probe=probe, atol=atol)
