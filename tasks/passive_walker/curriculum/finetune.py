"""PPO on the walker, BC-seeded with an annealed imitation loss or from scratch, with evaluations riding along.

:func:`train_ppo` runs one seed of :class:`~locomimic.agents.ppo.imitation.ImitationPpoRunner` in an
env of ``num_envs`` training worlds plus the :class:`RideAlongEval` groups, and reports the first
iteration whose frozen deterministic snapshot walked the full episode in every evaluation world
(*first stable gait*) as env steps ``iteration x num_steps_per_env x num_envs``.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
from omegaconf import OmegaConf

from locomimic.agents.ppo import ppo_config
from locomimic.agents.ppo.imitation import ImitationPpoRunner
from locomimic.envs import ManagerBasedRlEnv
from locomimic.tasks.passive_walker.curriculum.evaluation import RideAlongEval, StableGait, WalkerEpisodes
from locomimic.tasks.passive_walker.walker_env_cfg import PassiveWalkerEnvCfg, walker_ppo_cfg


@dataclass(kw_only=True)
class PpoStageCfg:
    num_envs: int = 256
    """Training worlds (on a CPU about 1.3x the step cost of 128 worlds for 2x the samples)."""
    iterations: int = 24
    """PPO iterations of each run (BC-seeded and from scratch)."""
    imitation_coef: float = 1.0
    """beta at iteration 0 of a BC-seeded run (scratch runs use 0)."""
    anneal_iterations: int = 16
    """Iterations over which the imitation weight falls to 0."""
    schedule: str = "linear"
    """The imitation weight's schedule: ``linear`` or ``exponential``."""
    critic_warmup_iterations: int = 2
    """BC-seeded runs: iterations that fit the critic before the actor moves."""
    freeze_bc_normalizer: bool = True
    """BC-seeded runs keep the BC policy's observation statistics instead of updating them."""
    init_std: float = 0.1
    """Initial action noise std of the actor [rad / m], the same for both runs."""
    reward_scale: float = 1.0
    """Weight of the progress reward."""
    learning_rate: float = 1e-3
    """Adam step size (the initial one under the adaptive schedule)."""
    lr_schedule: str = "adaptive"
    """rsl-rl's ``adaptive`` (KL-targeted step size) or ``fixed``."""
    hidden_dims: tuple[int, ...] = (96, 96)
    """Actor and critic hidden layers; the actor's must match the BC policy's."""
    episode_length_s: float = 10.0
    """Training and evaluation episode length (shorter only for smoke tests)."""
    eval_worlds: int = 8
    """Worlds per ride-along evaluation."""
    eval_interval: int = 2
    """Start an evaluation every this many iterations."""
    seed: int = 0
    """Seed of the envs and runners."""
    agent_overrides: dict = field(default_factory=dict)
    """Further overrides of the PPO dict (rsl-rl format), applied last."""


def ppo_agent_cfg(cfg: PpoStageCfg, bc_seeded: bool) -> dict:
    """PPO's defaults (``agents/ppo/config.yaml``) < the task's ``walker_ppo_cfg`` < this stage's fields."""
    stage = {
        "actor": {"hidden_dims": list(cfg.hidden_dims), "distribution_cfg": {"init_std": cfg.init_std}},
        "critic": {"hidden_dims": list(cfg.hidden_dims)},
        "algorithm": {"learning_rate": cfg.learning_rate, "schedule": cfg.lr_schedule},
        "imitation": {
            "coef": cfg.imitation_coef if bc_seeded else 0.0,
            "anneal_iterations": cfg.anneal_iterations,
            "schedule": cfg.schedule,
            "critic_warmup_iterations": cfg.critic_warmup_iterations if bc_seeded else 0,
        },
    }
    merged = OmegaConf.merge(ppo_config(), walker_ppo_cfg(), stage, cfg.agent_overrides)
    return OmegaConf.to_container(merged)


@dataclass
class PpoRun(StableGait):
    label: str
    runner: ImitationPpoRunner
    evals: list[tuple[int, WalkerEpisodes]]
    steps_per_iteration: int
    wall_s: float
    agent_cfg: dict


def eval_groups(env_cfg: PassiveWalkerEnvCfg, eval_interval: int, rollout_steps: int) -> int:
    """Groups needed so that a group is free every ``eval_interval`` iterations of ``rollout_steps`` env steps."""
    episode_steps = math.ceil(env_cfg.episode_length_s / (env_cfg.sim.timestep * env_cfg.decimation))
    span = math.ceil((episode_steps + 1) / rollout_steps) + 1  # iterations one evaluation occupies
    return math.ceil(span / eval_interval)


def train_ppo(cfg: PpoStageCfg, bc_policy=None, log_dir: str | Path | None = None, device: str = "cpu",
              label: str | None = None) -> PpoRun:  # fmt: skip
    """One PPO run; BC-seeded (actor from ``bc_policy``, imitation loss) when ``bc_policy`` is given."""
    bc_seeded = bc_policy is not None
    agent = ppo_agent_cfg(cfg, bc_seeded)
    env_cfg = PassiveWalkerEnvCfg(seed=cfg.seed, episode_length_s=cfg.episode_length_s)
    env_cfg.rewards["progress"].weight = cfg.reward_scale
    groups = eval_groups(env_cfg, cfg.eval_interval, agent["num_steps_per_env"])
    env_cfg.scene.num_envs = cfg.num_envs + groups * cfg.eval_worlds
    torch.manual_seed(cfg.seed)
    env = ManagerBasedRlEnv(env_cfg, device=device)
    evals = RideAlongEval(env, cfg.num_envs, groups, cfg.eval_worlds, cfg.eval_interval)

    def start_eval(runner: ImitationPpoRunner, iteration: int) -> None:
        evals.maybe_start(iteration, runner.alg.get_policy())

    t0 = time.perf_counter()
    runner = ImitationPpoRunner(
        evals.train_view(), agent, log_dir=log_dir, device=device, logger_backend="none" if log_dir is None else "tensorboard",
        on_iteration=start_eval,
    )  # fmt: skip
    if bc_seeded:
        runner.load_bc(bc_policy, freeze_normalizer=cfg.freeze_bc_normalizer)
    runner.learn(cfg.iterations)
    wall = time.perf_counter() - t0
    label = label or ("bc-seeded" if bc_seeded else "scratch")
    steps = agent["num_steps_per_env"] * cfg.num_envs
    return PpoRun(label, runner, list(evals.finish()), steps, wall, copy.deepcopy(agent))
