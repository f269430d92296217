"""PPO through rsl-rl: its ``OnPolicyRunner`` and ``PPO``, with locomimic's checkpoints, progress line and export."""

from __future__ import annotations

import contextlib
import copy
import io
import time
from pathlib import Path

import torch
from rsl_rl.runners import OnPolicyRunner
from tensordict import TensorDict

import locomimic
from locomimic.envs import ManagerBasedRlEnv, RslRlVecEnv
from locomimic.export import export_policy
from locomimic.rl import EpisodeStats, Iteration, MetricLogger, distributed, load_checkpoint, save_checkpoint
from locomimic.rl import training_iterations
from locomimic.rl.logger import clip_progress
from locomimic.rl.checkpoint import signature


def _writer_cfg(backend: str, project: str) -> str | dict:
    if backend == "wandb":
        return {"class_name": "WandbLogWriter", "project_name": project}
    return "tensorboard"


class PpoRunner(OnPolicyRunner):
    """``OnPolicyRunner`` over a :class:`ManagerBasedRlEnv`, satisfying :class:`locomimic.rl.Runner`.

    ``store_code_state`` (config key, default false) has rsl-rl write ``git/<repo>.diff`` (commit, status and
    uncommitted diff) of the locomimic checkout and of the repository holding rsl_rl into the run folder,
    and upload it with ``logger=wandb``; see docs/agents.md for why it is off by default.

    Under ``torchrun`` rsl-rl's PPO averages the gradients, the adaptive learning rate and the observation
    normalisers over the ranks; :meth:`learn` starts from rank 0's parameters. Ranks other than 0 keep
    no ``log_dir``: they write, log and print nothing.
    """

    def __init__(
        self,
        env: ManagerBasedRlEnv,
        cfg: dict,
        log_dir: str | Path | None = None,
        device: str = "cpu",
        logger_backend: str = "tensorboard",
        project: str = "locomimic",
    ):
        cfg = copy.deepcopy(cfg)
        cfg["logger"] = _writer_cfg(logger_backend, project)
        self.lm_env = env
        self.log_every = int(cfg.pop("log_interval", 1))
        store_code_state = bool(cfg.pop("store_code_state", False))
        rank_device = distributed.init(device)  # join torchrun's process group before rsl-rl reads it
        if rank_device != str(device):
            raise ValueError(f"PpoRunner: device {str(device)!r} under torchrun; expected {rank_device!r}")
        main = distributed.is_main_process()
        log_dir = str(log_dir) if log_dir and main else None
        # rsl-rl writes TensorBoard/wandb wherever it gets a log_dir; logger "none" keeps only checkpoints
        writer_dir = log_dir if logger_backend != "none" else None
        # rsl-rl prints the networks while building them: once is enough.
        with contextlib.nullcontext() if main else contextlib.redirect_stdout(io.StringIO()):
            super().__init__(RslRlVecEnv(env, cfg.pop("clip_actions", None)), cfg, writer_dir, device)
        self.logger.writer = None  # made by the first learn(): a run that fails to load its checkpoint stays as it was
        self._resumed_at: int | None = None
        if store_code_state:  # git/<repo>.diff of the checkout that ran, beside rsl-rl's own (the repo holding rsl_rl)
            self.add_git_repo_to_log(locomimic.__file__)
        else:  # rsl-rl (5.5) writes git/ and prints "Storing git diff ..." in this hook of init_logging_writer
            self.logger._store_code_state = lambda: []
        self.stats = EpisodeStats(env.num_envs, env.device, env.nan_resets, summary=env.log_summary)
        self.log_dir = Path(log_dir) if log_dir else None
        # metrics.jsonl as every locomimic runner writes it (rsl-rl's TensorBoard means run over 100 episodes)
        self.metrics = MetricLogger(self.log_dir, backend="none")
        self._obs: TensorDict | None = None  # the latest observation, where the next rollout starts

    def _configure_multi_gpu(self) -> None:
        """rsl-rl's multi-GPU fields from locomimic's process group (NCCL on CUDA, gloo on the CPU; rsl-rl
        would start its own, NCCL only)."""
        self.gpu_world_size = distributed.world_size()
        self.gpu_global_rank = distributed.rank()
        self.gpu_local_rank = distributed.local_rank()
        self.is_distributed = distributed.is_distributed()
        self.cfg["multi_gpu"] = None
        if self.is_distributed:
            self.cfg["multi_gpu"] = {
                "global_rank": self.gpu_global_rank,
                "local_rank": self.gpu_local_rank,
                "world_size": self.gpu_world_size,
            }

    @property
    def current_iteration(self) -> int:
        return self.current_learning_iteration

    @current_iteration.setter
    def current_iteration(self, value: int) -> None:
        self.current_learning_iteration = value

    def learn(self, num_iterations: int, init_at_random_ep_len: bool = False, deadline: float | None = None) -> None:
        env, alg = self.env, self.alg
        if init_at_random_ep_len:
            env.episode_length_buf = torch.randint_like(env.episode_length_buf, high=int(env.max_episode_length))
        if self.logger.writer is None and self.logger.log_dir is not None:
            self._open_writer()
        self._obs = env.get_observations().to(self.device)
        alg.train_mode()
        if self.is_distributed:
            alg.broadcast_parameters()  # actor, critic and their normalisers from rank 0
        for step in training_iterations(self, num_iterations, deadline, self.log_every, self.cfg["save_interval"]):
            self._iteration(step)

    def _open_writer(self) -> None:
        """rsl-rl's writer; on a resumed run, TensorBoard hides the events past the checkpoint (rsl-rl logs
        iteration index ``it`` as the step, so a checkpoint at ``k`` keeps steps ``0 .. k-1``)."""
        self.logger.init_logging_writer()
        from torch.utils.tensorboard import SummaryWriter

        if self._resumed_at is not None and isinstance(self.logger.writer, SummaryWriter):
            from tensorboard.compat.proto.event_pb2 import Event, SessionLog

            start = SessionLog(status=SessionLog.START)
            self.logger.writer.file_writer.add_event(Event(step=self._resumed_at, session_log=start))

    def collect(self) -> None:
        """One iteration's rollout: ``num_steps_per_env`` steps of every env into rsl-rl's storage."""
        env, alg = self.env, self.alg
        obs = self._obs if self._obs is not None else env.get_observations().to(self.device)
        with torch.inference_mode():
            for _ in range(self.cfg["num_steps_per_env"]):
                actions = alg.act(obs)
                obs, rewards, dones, extras = env.step(actions.to(env.device))
                obs, rewards, dones = obs.to(self.device), rewards.to(self.device), dones.to(self.device)
                alg.process_env_step(obs, rewards, dones, extras)
                self.logger.process_env_step(rewards, dones, extras, None)
                self.stats.update(rewards, dones.bool())
        self._obs = obs

    def update(self) -> dict[str, float]:
        """The returns and advantages of the last :meth:`collect`'s rollout, then PPO's epochs over it
        (the storage is cleared for the next one); the mean losses."""
        with torch.inference_mode():
            self.alg.compute_returns(self._obs)
        return self.alg.update()

    def _iteration(self, step: Iteration) -> None:
        t0 = time.time()
        self.collect()
        collect_time = time.time() - t0
        t1 = time.time()
        loss_dict = self.update()
        learn_time = time.time() - t1
        self.last_timing = {"collect_s": collect_time, "learn_s": learn_time}
        it = step.index
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl's multi-line report -> TensorBoard only
            self.logger.log(
                it=it, start_it=step.first, total_it=step.end, collect_time=collect_time, learn_time=learn_time,
                loss_dict=loss_dict, learning_rate=self.alg.learning_rate, action_std=self.alg.get_policy().output_std,
                rnd_weight=None,
            )
        if step.log_due:
            metrics = self.stats.pop()
            metrics["perf/steps_per_s"] = self.cfg["num_steps_per_env"] * self.env.num_envs / (collect_time + learn_time)
            self.last_metrics = {**metrics, **{f"loss/{k}": v for k, v in loss_dict.items()}}
            if distributed.is_main_process():
                self._progress(it, step.end, metrics, collect_time, learn_time)
                self.metrics.log(self.last_metrics, it + 1)

    def _progress(self, it: int, total: int, metrics: dict, collect: float, learn: float) -> None:
        parts = [f"it {it + 1:>5}/{total}", f"{metrics['perf/steps_per_s']:>9,.0f} steps/s"]
        if "episode/return" in metrics:
            parts += [f"return {metrics['episode/return']:8.3f}", f"ep len {metrics['episode/length']:6.1f}"]
        if metrics.get("sim/nan_resets"):
            parts.append(f"nan resets {metrics['sim/nan_resets']:.0f}")
        clips = clip_progress(metrics)
        if clips:
            parts.append(clips)
        parts.append(f"collect {collect:.2f}s learn {learn:.2f}s")
        parts.append(f"{self.metrics.elapsed_s:7.0f}s")
        print(" | ".join(parts), flush=True)

    # ------------------------------------------------------------------ Runner protocol
    def save(self, path: str | Path, infos: dict | None = None) -> None:
        state = self.alg.save()
        state["iter"] = self.current_learning_iteration
        state["elapsed_s"] = self.metrics.elapsed_s
        state["infos"] = infos
        save_checkpoint(state, path, sig=signature("ppo", self.lm_env))
        self.logger.save_model(str(path), self.current_learning_iteration)

    def load(self, path: str | Path, load_cfg: dict | None = None, strict: bool = True, map_location=None) -> dict:
        state = load_checkpoint(path, map_location=map_location or self.device, kind="locomimic PPO",
                                required=("actor_state_dict", "critic_state_dict", "iter"),
                                sig=signature("ppo", self.lm_env))
        if load_cfg is None and "optimizer_state_dict" not in state:  # a slim checkpoint: weights only
            load_cfg = {"actor": True, "critic": True, "optimizer": False, "iteration": True, "rnd": True}
        try:
            loaded = self.alg.load(state, load_cfg, strict)
        except RuntimeError as e:  # torch's long list of mismatched tensors: its first line is enough
            raise ValueError(f"checkpoint {path} does not fit this PPO config / env: {str(e).splitlines()[0]}") from e
        if loaded:
            self.current_learning_iteration = self._resumed_at = state["iter"]
            self.metrics.resume(self.current_learning_iteration, state.get("elapsed_s", 0.0))
        return state.get("infos")

    def act(self, obs: TensorDict, deterministic: bool = True) -> torch.Tensor:
        policy = self.alg.get_policy()
        with torch.inference_mode():
            return policy(obs.to(self.device), stochastic_output=not deterministic)

    def export_onnx(self, path: str | Path, metadata: dict | None = None) -> float:
        """The deterministic actor with its normaliser; checked by onnxruntime, returns the max error."""
        policy = self.alg.get_policy()
        module = policy.as_onnx(verbose=False)
        sample = torch.cat([self.env.get_observations()[g] for g in policy.obs_groups], dim=-1)[:64]
        return export_policy(module, policy.obs_dim, path, env=self.lm_env, metadata=metadata, probe=sample)
