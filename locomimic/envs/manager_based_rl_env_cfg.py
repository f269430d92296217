"""What an env is made of, apart from the env: a task's config imports this without the simulator,
tensordict or warp, so a command checks a config before those are loaded."""

from __future__ import annotations

from dataclasses import dataclass, field

from locomimic.managers.manager_term_config import (
    ActionTermCfg,
    CommandTermCfg,
    CurriculumTermCfg,
    EventTermCfg,
    ObservationGroupCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from locomimic.scene.scene import SceneCfg
from locomimic.sim.sim_cfg import SimulationCfg
from locomimic.utils.config import ConfigError
from locomimic.utils.validation import at_least, check_config


@dataclass(kw_only=True)
class ManagerBasedRlEnvCfg:
    """An env: a scene and one dict of terms per manager; a term set to ``None`` is left out."""

    scene: SceneCfg
    """The entities, the terrain and the number of worlds (``scene.num_envs``)."""
    observations: dict[str, ObservationGroupCfg | None]
    """Observation groups by name (``"policy"``, ``"critic"`` ...), each a TensorDict key of the output."""
    actions: dict[str, ActionTermCfg | None]
    """Action terms; the policy's action is their inputs concatenated, in this order."""
    rewards: dict[str, RewardTermCfg | None] = field(default_factory=dict)
    """Reward terms, summed as ``weight x term x step_dt``; a weight of 0 also removes a term."""
    terminations: dict[str, TerminationTermCfg | None] = field(default_factory=dict)
    """Termination terms: terminal states (``terminated``) and time limits (``time_out=True``: ``truncated``)."""
    commands: dict[str, CommandTermCfg | None] = field(default_factory=dict)
    """Command terms (goals such as a motion reference), read by the other terms through the command manager."""
    events: dict[str, EventTermCfg | None] = field(default_factory=dict)
    """Event terms at start-up, at reset or on a per-world timer (randomization, pushes)."""
    curriculum: dict[str, CurriculumTermCfg | None] = field(default_factory=dict)
    """Curriculum terms, run at each reset; an env with one is never recorded as a CUDA graph."""
    sim: SimulationCfg = field(default_factory=SimulationCfg)
    """Physics options (timestep, solver, contact buffers)."""
    decimation: int = field(default=4, metadata=at_least(1))
    """Physics steps per env step."""
    episode_length_s: float = 10.0
    """Episode length [s]; ``max_episode_length`` is its number of env steps (rounded up); terms such as
    ``mdp.time_out`` end the episode there."""
    seed: int = field(default=0, metadata=at_least(0))
    """Torch seed set when the env is built (``reset(seed=...)`` sets another)."""
    capture_step: bool = False
    """On CUDA, record the whole step (physics, managers, resets) as one CUDA graph and replay it
    (see :mod:`locomimic.envs.step_graph`); ignored on CPU and for envs with curriculum terms.
    Off by default until the replay is checked against the eager step on a GPU."""

    def check(self) -> None:
        """A task's checks beyond the numbers (e.g. that the files it reads exist), run by :func:`check_env_cfg`
        before anything is built; raise a ConfigError naming the key. None by default."""


def check_env_cfg(cfg: ManagerBasedRlEnvCfg) -> None:
    """Raise a ConfigError naming every bad number of the env config (sim, scene, every term and its params),
    keyed as the command line sets it (``env.sim.timestep``; the worlds are ``env.num_envs``), an episode
    shorter than one env step, and the task's own :meth:`~ManagerBasedRlEnvCfg.check`."""
    check_config(cfg, "env", renames={"env.scene.num_envs": "env.num_envs"})
    cfg.check()
    length, step = cfg.episode_length_s, cfg.sim.timestep * cfg.decimation
    if not length >= step:  # shorter would end every episode at its first step
        raise ConfigError(f"env.episode_length_s={length!r}: expected a positive number of seconds, at least one env "
                          f"step ({step:g} s)")
