"""The RL environment: a scene on MuJoCo Warp composed from managers.

One :meth:`ManagerBasedRlEnv.step` (all on the device, no host sync):

    actions -> ActionManager.process -> ctrl; physics x decimation (one captured graph)
    -> kinematics -> terminations, rewards (x step dt) -> auto-reset of finished worlds
    -> commands advance -> interval events -> observations
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
from tensordict import TensorDict

from locomimic.managers import (
    ActionManager,
    CommandManager,
    CurriculumManager,
    EventManager,
    ObservationManager,
    RewardManager,
    TerminationManager,
)
from locomimic.managers.manager_term_config import (
    ActionTermCfg,
    CommandTermCfg,
    CurriculumTermCfg,
    EventTermCfg,
    ObservationGroupCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from locomimic.scene import Scene, SceneCfg
from locomimic.sim import Simulation, SimulationCfg


@dataclass(kw_only=True)
class ManagerBasedRlEnvCfg:
    scene: SceneCfg
    observations: dict[str, ObservationGroupCfg | None]
    actions: dict[str, ActionTermCfg | None]
    rewards: dict[str, RewardTermCfg | None] = field(default_factory=dict)
    terminations: dict[str, TerminationTermCfg | None] = field(default_factory=dict)
    commands: dict[str, CommandTermCfg | None] = field(default_factory=dict)
    events: dict[str, EventTermCfg | None] = field(default_factory=dict)
    curriculum: dict[str, CurriculumTermCfg | None] = field(default_factory=dict)
    sim: SimulationCfg = field(default_factory=SimulationCfg)
    decimation: int = 4
    """Physics steps per env step."""
    episode_length_s: float = 10.0
    seed: int = 0


class ManagerBasedRlEnv:
    def __init__(self, cfg: ManagerBasedRlEnvCfg, device: str | torch.device = "cpu"):
        self.cfg = cfg
        if cfg.scene.num_envs < 1:
            raise ValueError(f"scene.num_envs must be >= 1, got {cfg.scene.num_envs}")
        if cfg.decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {cfg.decimation}")
        torch.manual_seed(cfg.seed)
        self.scene = Scene(cfg.scene)
        self.sim = Simulation(self.scene.mj_model, cfg.scene.num_envs, device, cfg.sim, self.scene.mj_data)
        self.device = self.sim.device
        self.num_envs = cfg.scene.num_envs
        for entity in self.scene.entities.values():
            entity.bind(self.sim)
        self.physics_dt = cfg.sim.timestep
        self.step_dt = cfg.sim.timestep * cfg.decimation
        self.max_episode_length = math.ceil(cfg.episode_length_s / self.step_dt)
        self.max_episode_length_s = cfg.episode_length_s
        n, dev = self.num_envs, self.device
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.common_step_counter = 0
        self.noise_enabled = True
        """Observation noise on (training); :meth:`eval_mode` turns it off."""
        self.record_final_obs = False
        """When set, ``extras["final_obs"]`` holds the pre-reset observation of every world."""
        self.nan_resets = torch.zeros((), device=dev)
        self.extras: dict = {"log": {}}

        # startup events may expand model fields: before any graph is captured
        self.event_manager = EventManager(cfg.events, self)
        self.event_manager.apply("startup")
        self.command_manager = CommandManager(cfg.commands, self)
        self.action_manager = ActionManager(cfg.actions, self)
        self.termination_manager = TerminationManager(cfg.terminations, self)
        self.reward_manager = RewardManager(cfg.rewards, self)
        self.curriculum_manager = CurriculumManager(cfg.curriculum, self)
        self.sim.forward()
        self.observation_manager = ObservationManager(cfg.observations, self)
        self.obs: TensorDict | None = None

    # ------------------------------------------------------------------ spaces
    @property
    def num_actions(self) -> int:
        return self.action_manager.action_dim

    @property
    def observation_dims(self) -> dict[str, int]:
        return dict(self.observation_manager.group_dims)

    def eval_mode(self, enabled: bool = True) -> ManagerBasedRlEnv:
        """Deterministic evaluation: observation noise off."""
        self.noise_enabled = not enabled
        return self

    # ------------------------------------------------------------------ reset / step
    def reset(self, seed: int | None = None) -> tuple[TensorDict, dict]:
        if seed is not None:
            torch.manual_seed(seed)
        all_envs = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._reset_envs(all_envs)
        self.sim.forward()
        self.obs = self.observation_manager.compute()
        return self.obs, self.extras

    def step(self, action: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        if self.obs is None:
            self.reset()
        self.action_manager.process(action.to(self.device))
        self.action_manager.apply()
        self.sim.step(self.cfg.decimation)
        self.sim.forward()
        self.episode_length_buf += 1
        self.common_step_counter += 1

        terminated, truncated = self.termination_manager.compute()
        reward = self.reward_manager.compute(self.step_dt)
        if self.cfg.sim.nan_guard:
            bad = self.sim.nonfinite_worlds()
            self.nan_resets += bad.sum()
            terminated = terminated | bad
            truncated = truncated & ~bad
            reward = torch.where(bad, torch.zeros_like(reward), reward)
        done = terminated | truncated
        final_obs = self.observation_manager.compute(update_history=False) if self.record_final_obs else None

        self.extras = {"log": {}}
        self._reset_envs(done)
        self.sim.forward()
        self.command_manager.compute(self.step_dt)
        self.event_manager.apply("interval", dt=self.step_dt)
        self.obs = self.observation_manager.compute()
        self.extras["time_outs"] = truncated
        self.extras["log"]["sim/nan_resets"] = self.nan_resets
        if final_obs is not None:
            keep = done.unsqueeze(-1)
            self.extras["final_obs"] = TensorDict(
                {k: torch.where(keep, final_obs[k], self.obs[k]) for k in self.obs.keys()},
                batch_size=[self.num_envs],
                device=self.device,
            )
        return self.obs, reward, terminated, truncated, self.extras

    def _reset_envs(self, env_mask: torch.Tensor) -> None:
        log = self.extras.setdefault("log", {})
        log.update(self.curriculum_manager.compute(env_mask))
        log.update(self.reward_manager.reset(env_mask))
        log.update(self.termination_manager.reset(env_mask))
        self.sim.reset(env_mask)
        self.event_manager.apply("reset", env_mask)
        log.update(self.command_manager.reset(env_mask))
        self.action_manager.reset(env_mask)
        self.observation_manager.reset(env_mask)
        self.event_manager.reset(env_mask)
        self.episode_length_buf.masked_fill_(env_mask, 0)

    def close(self) -> None:
        pass
