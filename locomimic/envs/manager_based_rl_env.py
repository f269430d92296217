"""The RL environment: a scene on MuJoCo Warp composed from managers.

One :meth:`ManagerBasedRlEnv.step`, all on the device with no host sync; each stage reads what the
ones before it wrote:

1. ``ActionManager.process`` and ``apply``: the action becomes the actuators' ``ctrl``.
2. ``Simulation.step(decimation)``: the physics substeps (and the substep hooks of terms).
3. ``Simulation.forward``: kinematics of the state physics produced, read by 4 to 7.
4. ``TerminationManager.compute``: ``terminated``, ``truncated``.
5. The NaN guard and ``RewardManager.compute``: weighted terms x ``step_dt``.
6. ``CommandManager.update_metrics``: the commands' metrics of this state (a world that ends
   keeps those of its last full step).
7. The final observation, when a runner asked for it (``record_final_obs``).
8. Reset of the finished worlds: logs, ``Simulation.reset``, reset events and
   ``CommandManager.reset(done, terminated)`` write their ``qpos`` / ``qvel``.
9. ``CommandManager.compute``: the commands advance (a motion clip that ran out restarts, moving
   its robot).
10. ``Simulation.forward``: one kinematics pass for the writes of 8 and 9.
11. ``EventManager.apply("interval")``: pushes and other timed events.
12. ``ObservationManager.compute``.

With ``capture_step=True`` on CUDA the whole step is recorded once as a CUDA graph and replayed
(:mod:`.step_graph`); otherwise it runs op by op, with the physics substeps alone as a captured
graph (a CUDA graph, or warp's CPU graph on the CPU).
"""

from __future__ import annotations

import logging
import math

import torch
from tensordict import TensorDict

from locomimic.envs.manager_based_rl_env_cfg import ManagerBasedRlEnvCfg, check_env_cfg
from locomimic.envs.step_graph import StepGraph, rebound_tensors, state_tensors
from locomimic.managers import (
    ActionManager,
    CommandManager,
    CurriculumManager,
    EventManager,
    ObservationManager,
    RewardManager,
    TerminationManager,
)
from locomimic.scene import Scene
from locomimic.sim import Simulation
from locomimic.sim.memory import ray_bytes_per_world, sim_bytes_per_world
from locomimic.utils.memory import check_fits

logger = logging.getLogger(__name__)

_NOT_STATE = ("obs", "extras", "_step_graphs")  # step outputs and the recordings themselves

ENV_COPIES_OF_STATE = 16
"""The env's own buffers of a world, in float32 copies of its state (``nq + nv + nu + 13 nbody + nsensordata``):
observation groups and their noise, the managers' per-world buffers, the commands' state, a step's
temporaries. Measured: G1 tracking 17 kB a world beside the sim (this allows 33 kB), Cartpole under 1 kB (2.8)."""


def ray_geom_groups(cfg: ManagerBasedRlEnvCfg) -> set[tuple[int, ...]]:
    """The geom groups of each ray context the env's terms will share: one per distinct set, from the terms whose
    function says which it casts against (``ray_geom_groups(params)``, e.g. the height scan)."""
    groups = [g for g in cfg.observations.values() if g is not None]
    terms = [t for g in groups for t in g.terms.values()]
    terms += [*cfg.rewards.values(), *cfg.terminations.values(), *cfg.curriculum.values()]
    out = set()
    for term in (t for t in terms if t is not None):
        of = getattr(term.func, "ray_geom_groups", None)
        if callable(of):
            out.add(tuple(sorted(of(term.params))))
    return out


def estimate_bytes_per_world(cfg: ManagerBasedRlEnvCfg, scene: Scene) -> int:
    """Device bytes one world of ``cfg`` takes: the sim's (its data, the scratch of the captured substeps, the
    randomized model fields, :func:`~locomimic.sim.memory.sim_bytes_per_world`), the ray terms' BVHs
    (:func:`~locomimic.sim.memory.ray_bytes_per_world`, one per set of geom groups) and the env's own buffers
    (:data:`ENV_COPIES_OF_STATE`). Allocates nothing that grows with ``num_envs``."""
    m = scene.mj_model
    fields = list(cfg.sim.extra_model_fields)
    for term in (t for t in cfg.events.values() if t is not None):
        fields += list(getattr(term.func, "model_fields", ()))
        if isinstance(term.params.get("field"), str):  # mdp.randomize_field
            fields.append(term.params["field"])
    sim = sim_bytes_per_world(m, scene.mj_data, cfg.sim, cfg.decimation, fields)
    rays = sum(ray_bytes_per_world(m, groups) for groups in ray_geom_groups(cfg))
    state = m.nq + m.nv + m.nu + 13 * m.nbody + m.nsensordata
    return sim + rays + 4 * ENV_COPIES_OF_STATE * int(state)


class ManagerBasedRlEnv:
    def __init__(self, cfg: ManagerBasedRlEnvCfg, device: str | torch.device = "cpu"):
        self.cfg = cfg
        check_env_cfg(cfg)  # before anything is built: a bad value fails here, naming its key
        torch.manual_seed(cfg.seed)
        self.scene = Scene(cfg.scene)
        self.bytes_per_world = estimate_bytes_per_world(cfg, self.scene)
        """The estimate of the device memory a world takes (sim and env buffers), checked before allocating."""
        check_fits(cfg.scene.num_envs, self.bytes_per_world, device)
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
        """Worlds reset so far because their state turned non-finite (the NaN guard), a device scalar."""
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
        self._step_graphs: dict[tuple[bool, bool], StepGraph | None] = {}
        """Recorded steps by (noise on, final obs recorded); None where the step could not be recorded."""

    # ------------------------------------------------------------------ spaces
    @property
    def num_actions(self) -> int:
        return self.action_manager.action_dim

    @property
    def observation_dims(self) -> dict[str, int]:
        return dict(self.observation_manager.group_dims)

    def log_summary(self) -> dict[str, float]:
        """The managers' statistics since the last call that per-episode means cannot give (the motion
        command's per-clip figures, ``clips/*``), as host floats: what a runner adds to its logged row."""
        return self.command_manager.log_summary()

    def eval_mode(self, enabled: bool = True) -> ManagerBasedRlEnv:
        """Deterministic evaluation: observation noise off."""
        self.noise_enabled = not enabled
        return self

    # ------------------------------------------------------------------ reset / step
    def reset(self, seed: int | None = None) -> tuple[TensorDict, dict]:
        if seed is not None:
            torch.manual_seed(seed)
        all_envs = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._reset_envs(all_envs, terminated=torch.zeros_like(all_envs))
        self.sim.forward()
        self.obs = self.observation_manager.compute()
        return self.obs, self.extras

    def step(self, action: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        if self.obs is None:
            self.reset()
        action = action.to(self.device)
        self.common_step_counter += 1
        if not self._capturable():
            return self._finish(*self._step(action))
        key = (self.noise_enabled, self.record_final_obs)
        if key not in self._step_graphs:  # first step with these switches: eager, and the in-place audit
            before = self.state_pointers()
            out = self._finish(*self._step(action))
            moved = rebound_tensors(before, self.state_pointers())
            if moved:
                logger.warning("env step not captured as a CUDA graph: these tensors are replaced instead of "
                            "updated in place during a step: %s", ", ".join(moved[:8]))
            self._step_graphs[key] = None if moved else self._record(action)
            return out
        graph = self._step_graphs[key]
        if graph is None:
            return self._finish(*self._step(action))
        return self._finish(*graph.replay(action))

    def _record(self, action: torch.Tensor) -> StepGraph | None:
        try:
            return StepGraph(self._step, action, self.sim.wp_device)
        except RuntimeError as e:  # an op that cannot be captured: say which, and stay eager
            logger.warning("env step not captured as a CUDA graph (%s); running it op by op", e)
            return None

    def state_pointers(self) -> dict[str, int]:
        """Data pointer of every state tensor of the env, its managers and terms, by attribute path
        (what a recorded step needs to stay put; see :mod:`.step_graph`)."""
        return state_tensors(self, skip=_NOT_STATE)

    def drop_step_graphs(self) -> None:
        """Forget the recorded steps (after changing a Python value that terms read, e.g. a weight)."""
        self._step_graphs.clear()

    def _capturable(self) -> bool:
        return self.device.type == "cuda" and self.cfg.capture_step and not self.curriculum_manager.active

    def _finish(self, obs, reward, terminated, truncated, extras):
        self.obs, self.extras = obs, extras
        return obs, reward, terminated, truncated, extras

    def _step(self, action: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, torch.Tensor, dict]:
        """One env step on the device (the body that :class:`StepGraph` records), in the order of the
        module docstring."""
        self.action_manager.process(action)
        self.action_manager.apply()
        self.sim.step(self.cfg.decimation)
        self.sim.forward()  # the rewards judge the state this step produced
        self.episode_length_buf += 1

        terminated, truncated = self.termination_manager.compute()
        # a world whose state turned NaN/Inf ends now and is reset below; its step earns nothing, so the
        # NaN never reaches the reward or the episode sums that Episode_Reward/* logs
        bad = self.sim.nonfinite_worlds() if self.cfg.sim.nan_guard else None
        reward = self.reward_manager.compute(self.step_dt, invalid=bad)
        if bad is not None:
            self.nan_resets += bad.sum()
            terminated = terminated | bad
            truncated = truncated & ~bad
        done = terminated | truncated
        self.command_manager.update_metrics(ending=done)
        final_obs = self.observation_manager.compute(update_history=False) if self.record_final_obs else None

        self.extras = {"log": {}}
        self._reset_envs(done, terminated)
        self.command_manager.compute(self.step_dt)
        self.sim.forward()  # once, for the resets' and the commands' writes
        self.event_manager.apply("interval", dt=self.step_dt)
        obs = self.observation_manager.compute()
        extras = self.extras
        extras["time_outs"] = truncated
        extras["log"]["sim/nan_resets"] = self.nan_resets
        if final_obs is not None:
            keep = done.unsqueeze(-1)
            extras["final_obs"] = TensorDict(
                {k: torch.where(keep, final_obs[k], obs[k]) for k in obs.keys()},
                batch_size=[self.num_envs],
                device=self.device,
            )
        return obs, reward, terminated, truncated, extras

    def _reset_envs(self, env_mask: torch.Tensor, terminated: torch.Tensor) -> None:
        """Reset the worlds of ``env_mask``; ``terminated`` marks those that ended in a terminal state.
        Writes ``qpos`` / ``qvel`` only: the caller recomputes the kinematics."""
        log = self.extras.setdefault("log", {})
        log.update(self.curriculum_manager.compute(env_mask))
        log.update(self.reward_manager.reset(env_mask))
        log.update(self.termination_manager.reset(env_mask))
        self.sim.reset(env_mask)
        self.event_manager.apply("reset", env_mask)
        log.update(self.command_manager.reset(env_mask, terminated))
        self.action_manager.reset(env_mask)
        self.observation_manager.reset(env_mask)
        self.event_manager.reset(env_mask)
        self.episode_length_buf.masked_fill_(env_mask, 0)

    def close(self) -> None:
        pass
