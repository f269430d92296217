"""SAC / MeanSAC training loop: collect one batched env step, store it, take a few gradient steps, log.

One iteration is ``num_steps_per_iteration`` batched steps of all envs followed by
``num_updates_per_iteration`` critic updates (and every ``policy_frequency``-th an actor update).

With ``demos.source`` set (:class:`~locomimic.rl.demo_config.DemosCfg`), the demonstrations are read (or a
policy is rolled out in ``env``) before the first collection, written into the replay buffer, and every
update draws its annealed share of the batch from them and weighs the actor's behaviour-cloning term by
its annealed beta (:mod:`locomimic.rl.demo_mixing`).

Under ``torchrun`` each rank collects into its own replay buffer with its own seed; :meth:`SacRunner.learn`
starts every rank from rank 0's networks and :class:`Sac` averages every gradient over the ranks, so the
networks stay identical. Only rank 0 prints, logs and checkpoints.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict

from locomimic.agents.sac.algorithm import Sac
from locomimic.agents.sac.config import SacCfg
from locomimic.agents.sac.export import DeterministicPolicy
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


class SacRunner:
    """Trains :class:`~locomimic.agents.sac.algorithm.Sac` on a batched env (the ``Runner`` protocol).

    Checkpoints (``model_<iteration>.pt`` in ``log_dir``) hold the networks, target critics,
    optimizers, log(alpha), observation normalisers, the update counter and the iteration, but
    **not the replay buffer** (at the report's scale it is gigabytes). After :meth:`load`, training
    continues from the saved iteration with the current policy collecting into an empty buffer;
    gradient steps resume once it again holds ``learning_starts`` iterations of data.
    """

    def __init__(
        self,
        env,
        cfg: SacCfg,
        log_dir: str | Path | None = None,
        device: str | torch.device = "cpu",
        logger_backend: Literal["tensorboard", "wandb", "none"] = "tensorboard",
        project: str = "locomimic",
    ):
        self.env = env
        self.cfg = cfg
        self.device = torch.device(device)
        self.log_dir = Path(log_dir) if log_dir is not None and distributed.is_main_process() else None
        dims = env.observation_dims
        if cfg.actor_obs_group not in dims:
            raise ValueError(
                f"SacCfg.actor_obs_group={cfg.actor_obs_group!r} is not an env observation group: {sorted(dims)}"
            )
        critic_group = cfg.critic_obs_group if cfg.critic_obs_group in dims else cfg.actor_obs_group

        seed = distributed.rank_seed(cfg.seed)
        torch.manual_seed(seed)
        self.alg = Sac(cfg, dims, env.num_actions, critic_group).to(self.device)
        self.buffer = ReplayBuffer(
            cfg.buffer_capacity_per_env,
            env.num_envs,
            {g: dims[g] for g in (cfg.actor_obs_group, critic_group)},
            env.num_actions,
            self.device,
        )
        # Updates start once the buffer holds this many steps per env (it cannot hold more than capacity).
        self._warmup_steps = max(1, min(cfg.learning_starts * cfg.num_steps_per_iteration, cfg.buffer_capacity_per_env))
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self.demos: DemoMixer | None = None
        """The demonstrations and their schedules, read by :meth:`prepare`; None without ``demos.source``."""
        self._demo_groups = [cfg.actor_obs_group, critic_group]
        self.collector = Collector(env)
        self.logger = MetricLogger(self.log_dir, backend=logger_backend, config=cfg.to_dict(), project=project)
        self.current_iteration = 0
        if distributed.is_main_process():
            print(
                f"[SacRunner] actor reads {cfg.actor_obs_group!r}, critics read {critic_group!r}; replay buffer "
                f"{cfg.buffer_capacity_per_env} x {env.num_envs} transitions = "
                f"{self.buffer.memory_bytes() / 2**20:.1f} MiB on {self.device}",
                flush=True,
            )

    def prepare(self) -> None:
        """What training needs before its first step and a rebuilt run (eval, play, export) does not: the
        demonstrations, read or rolled out in the env (the collector then starts from a fresh reset), and the
        buffer pre-filled with them. ``collect``, ``update`` and ``learn`` call it; it runs once."""
        if self.demos is None and self.cfg.demos.enabled:
            self.demos = load_demos(self.cfg.demos, self.env, self._demo_groups, self.buffer, self.cfg.batch_size,
                                    self.device, self.generator, observe=self.alg.observe, who="SacRunner")
            self.collector = Collector(self.env)

    # --- training ---
    def _random_action(self) -> torch.Tensor:
        shape = (self.env.num_envs, self.env.num_actions)
        return 2 * torch.rand(shape, generator=self.generator, device=self.device) - 1

    def collect(self) -> None:
        """One iteration's experience: ``num_steps_per_iteration`` batched steps of every env into the
        replay buffer; uniform random actions during the first ``learning_starts`` iterations."""
        self.prepare()
        for _ in range(self.cfg.num_steps_per_iteration):
            if self.current_iteration < self.cfg.learning_starts:
                action = self._random_action()
            else:
                action = self.alg.act(self.collector.obs, deterministic=False, generator=self.generator)
            transition = self.collector.step(action)
            self.alg.observe(transition.obs)
            self.buffer.add(transition)

    def update(self) -> dict[str, torch.Tensor | float]:
        """One iteration's gradient steps (none until the buffer holds ``learning_starts`` iterations);
        their mean metrics as device scalars (no host sync), the demonstrations' schedules as floats."""
        self.prepare()
        if self.buffer.steps_per_env < self._warmup_steps:
            return {}
        per_key: dict[str, list[torch.Tensor]] = defaultdict(list)
        first = self.alg.num_critic_updates
        for _ in range(self.cfg.num_updates_per_iteration):
            if self.demos is None:
                metrics = self.alg.update(self.buffer.sample(self.cfg.batch_size, self.generator), self.generator)
            else:
                u = self.alg.num_critic_updates
                batch, bc, beta = self.demos.sample(u, self.buffer, self.generator)
                metrics = self.alg.update(batch, self.generator, bc, beta)
            for key, value in metrics.items():
                per_key[key].append(value)
        out: dict[str, torch.Tensor | float] = {key: torch.stack(values).mean() for key, values in per_key.items()}
        if self.demos is not None and out:  # the schedules over these updates, host floats (no device work)
            out |= self.demos.metrics(range(first, self.alg.num_critic_updates))
        return out

    def first_update_iteration(self, done: int) -> int | None:
        """The iteration (counted from 1, as the console does) of the first update, after ``done``
        iterations without one: the buffer holds ``learning_starts`` iterations of data then.
        ``None`` when updates are switched off (``num_updates_per_iteration=0``)."""
        if self.cfg.num_updates_per_iteration == 0:
            return None
        missing = self._warmup_steps - self.buffer.steps_per_env
        return done + max(1, math.ceil(missing / self.cfg.num_steps_per_iteration))

    def _no_update_note(self, done: int) -> str:
        first = self.first_update_iteration(done)
        if first is None:
            return "no update: num_updates_per_iteration=0"
        return f"no update yet (learning_starts={self.cfg.learning_starts}): the first at it {first}"

    def learn(self, num_iterations: int, deadline: float | None = None) -> None:
        cfg = self.cfg
        env_steps = self.env.num_envs * cfg.num_steps_per_iteration
        window = _EpisodeWindow()
        distributed.broadcast_module(self.alg)
        ran, updated = 0, False
        for step in training_iterations(self, num_iterations, deadline, cfg.log_interval, cfg.save_interval):
            start = time.perf_counter()
            self.collect()
            metrics = self.update()
            ran, updated = ran + 1, updated or bool(metrics)
            num_updates = cfg.num_updates_per_iteration if metrics else 0
            env_log = {f"env/{k}": v for k, v in self.collector.extras.get("log", {}).items()}
            values = _to_floats(metrics | env_log, self.device)  # the one device sync of the iteration
            values |= self.collector.stats.pop()
            elapsed = time.perf_counter() - start
            values["perf/steps_per_s"] = env_steps / elapsed
            values["perf/updates_per_s"] = num_updates / elapsed
            values["perf/buffer_steps_per_env"] = float(self.buffer.steps_per_env)
            self.logger.log(values, step.index + 1)
            window.add(values)
            if step.log_due and distributed.is_main_process():
                note = None if metrics else self._no_update_note(step.index + 1)
                self.logger.progress(step.index, step.end, values | window.pop(), note=note)
        if ran and not updated and distributed.is_main_process():
            print(self._untrained_message(ran), flush=True)

    def _untrained_message(self, ran: int) -> str:
        """What a ``learn`` call of ``ran`` iterations without a single gradient step says at its end."""
        done, first = self.current_iteration, self.first_update_iteration(self.current_iteration)
        head = f"[SacRunner] ended at iteration {done} before its first update: these {ran} iterations trained nothing"
        if first is None:
            return f"{head} (agent.num_updates_per_iteration=0)."
        return (f"{head}. Updates start once the replay buffer holds learning_starts={self.cfg.learning_starts} "
                f"iterations of data ({self._warmup_steps} steps per env; it holds {self.buffer.steps_per_env}), "
                f"at iteration {first}: run more iterations or lower agent.learning_starts.")

    # --- checkpoints ---
    @property
    def signature(self) -> dict:
        """What a checkpoint must match to load (:func:`locomimic.rl.checkpoint.signature`)."""
        return signature("meansac" if self.cfg.mean_q else "sac", self.env)

    def save(self, path: str | Path) -> None:
        state = {
            "iteration": self.current_iteration,
            "elapsed_s": self.logger.elapsed_s,
            "cfg": self.cfg.to_dict(),
            "algorithm": self.alg.training_state(),
            "generator": self.generator.get_state(),
        }
        save_checkpoint(state, path, sig=self.signature)

    def load(self, path: str | Path) -> None:
        state = load_checkpoint(path, map_location=self.device, kind="locomimic SAC",
                                required=("iteration", "algorithm", "generator"), sig=self.signature)
        try:
            self.alg.load_training_state(state["algorithm"])
        except (KeyError, RuntimeError) as e:
            raise ValueError(f"checkpoint {path} does not match this SAC config / env: {e}") from e
        if distributed.is_main_process():  # the saved stream is rank 0's: the others keep their own
            self.generator.set_state(state["generator"].cpu())  # generator states are CPU byte tensors
        self.current_iteration = int(state["iteration"])
        self.logger.resume(self.current_iteration, state.get("elapsed_s", 0.0))

    # --- deployment ---
    def act(self, obs: TensorDict, deterministic: bool = True) -> torch.Tensor:
        return self.alg.act(obs, deterministic=deterministic, generator=self.generator)

    def frozen_policy(self) -> DeterministicPolicy:
        """A CPU copy of the deterministic actor with its normaliser, ``obs [B, D] -> actions [B, A]`` (what
        ONNX exports; it reads the ``actor_obs_group``): a snapshot that later updates leave alone."""
        return DeterministicPolicy(self.alg.actor_normalizer, self.alg.actor)

    def export_onnx(self, path: str | Path, metadata: dict | None = None) -> float:
        """Write the deterministic actor with its normaliser to ONNX; returns the onnxruntime max error."""
        policy = self.frozen_policy()
        obs_dim = self.env.observation_dims[self.cfg.actor_obs_group]
        probe = self.collector.obs[self.cfg.actor_obs_group][:64]  # the observations a deployed policy sees
        return export_policy(policy, obs_dim, path, env=self.env, metadata=metadata, probe=probe)

    def close(self) -> None:
        """Flush and close the metric logger."""
        self.logger.close()


def _to_floats(metrics: dict[str, torch.Tensor | float], device: torch.device) -> dict[str, float]:
    """Scalar tensors to floats with a single device-to-host copy; host numbers as they are."""
    tensors = {k: v for k, v in metrics.items() if isinstance(v, torch.Tensor)}
    out = {k: float(v) for k, v in metrics.items() if k not in tensors}
    if tensors:
        stacked = torch.stack([v.to(device=device, dtype=torch.float32).reshape(()) for v in tensors.values()])
        out |= dict(zip(tensors.keys(), stacked.tolist()))
    return out


class _EpisodeWindow:
    """Episode means over all iterations since the last progress line (one iteration often ends none)."""

    def __init__(self):
        self._reset()

    def _reset(self) -> None:
        self.sums = {"episode/return": 0.0, "episode/length": 0.0}
        self.count = 0.0
        self.nan_resets = 0.0

    def add(self, values: dict[str, float]) -> None:
        self.nan_resets += values.get("sim/nan_resets", 0.0)
        count = values.get("episode/count", 0.0)
        if count > 0:
            for key in self.sums:
                self.sums[key] += values[key] * count
            self.count += count

    def pop(self) -> dict[str, float]:
        out = {key: total / self.count for key, total in self.sums.items()} if self.count > 0 else {}
        out["sim/nan_resets"] = self.nan_resets  # summed over the window, not the last iteration's
        self._reset()
        return out
