"""Deterministic evaluation of walker policies: one 10 s episode per world, falls and progress.

On a CPU, MuJoCo Warp's cost is per kernel launch, so 8 worlds cost nearly as much as 300: a 10 s
episode takes about a minute whatever the world count. Two consequences shape this module:

* :func:`evaluate` rolls out several policies at once, each on its own block of worlds of one env.
* :class:`RideAlongEval` adds evaluation worlds to the PPO training env: the learner sees only the
  first ``num_train`` worlds (:meth:`RideAlongEval.train_view`), while groups of extra worlds run
  frozen deterministic snapshots of the policy, one full episode each, started every few
  iterations. Evaluating during training then costs a few percent instead of doubling it.

An episode is *stable* when it lasts the full episode without a fall; progress per step is the
forward distance of the torso (the task reward divided by its weight, the reward scale) over the
steps of a full episode, so a walker that falls early scores low however fast it dived.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from tensordict import TensorDict

from locomimic.rl import EpisodeStats
from locomimic.utils.progress import track

Actor = Callable[[TensorDict], torch.Tensor]


def progress_weight(env) -> float:
    return float(env.cfg.rewards["progress"].weight)


@dataclass
class WalkerEpisodes:
    """The first episode of each of W worlds from a reset: a host snapshot, summarised for the tables."""

    steps: torch.Tensor  # [W] env steps survived (the full episode when no fall)
    fell: torch.Tensor  # [W] bool
    distance: torch.Tensor  # [W] forward progress [m]
    step_dt: float
    episode_steps: int
    """Steps of a full episode: progress per step is distance / episode_steps, so a fall ends progress."""

    @staticmethod
    def of(stats: EpisodeStats, sl: slice, env) -> WalkerEpisodes:
        """The first episodes ``stats`` recorded for the worlds ``sl`` (copies, never views); its returns
        are distances, as the walker's evaluations feed it the reward divided by its weight."""
        copy = lambda x: x[sl].detach().to("cpu", copy=True)  # noqa: E731
        return WalkerEpisodes(copy(stats.first_length), copy(stats.first_terminated), copy(stats.first_return),
                              env.step_dt, env.max_episode_length)

    def summary(self) -> dict[str, float]:
        per_step = self.distance / self.episode_steps
        return {
            "worlds": int(len(self.steps)),
            "falls": int(self.fell.sum()),
            "episode_s": float(self.steps.float().mean()) * self.step_dt,
            "distance_m": float(self.distance.mean()),
            "progress_per_step": float(per_step.mean()),
            "progress_per_step_std": float(per_step.std(unbiased=False)),
        }

    @property
    def stable(self) -> bool:
        return not bool(self.fell.any())


class StableGait:
    """The *first stable gait* of a run whose ride-along evaluations are ``evals`` (``[(iteration,
    WalkerEpisodes)]``) at ``steps_per_iteration`` env steps an iteration: the first snapshot that walked
    the full episode in every evaluation world."""

    evals: list[tuple[int, WalkerEpisodes]]
    steps_per_iteration: int

    @property
    def first_stable_iteration(self) -> int | None:
        return next((it for it, stats in self.evals if stats.stable), None)

    @property
    def steps_to_stable(self) -> int | None:
        it = self.first_stable_iteration
        return None if it is None else it * self.steps_per_iteration


def _first_episodes(env) -> EpisodeStats:
    """Per-world first-episode bookkeeping over all worlds of ``env`` (no host sync per step)."""
    return EpisodeStats(env.num_envs, env.device, record_first=True)


def evaluate(env, actors: dict[str, Actor], seed: int = 0, on_step: Callable | None = None) -> dict[str, WalkerEpisodes]:
    """One deterministic episode per world, from a seeded reset; the worlds are split into equal
    blocks, one per actor (in ``actors`` order). ``on_step(env)`` runs after every env step."""
    n, k = env.num_envs, len(actors)
    if n % k:
        raise ValueError(f"evaluate: num_envs={n} is not a multiple of the {k} actors")
    w = n // k
    env.eval_mode()
    obs, _ = env.reset(seed=seed)
    stats = _first_episodes(env)
    stats.start(torch.ones(n, dtype=torch.bool, device=env.device))
    scale = progress_weight(env)
    with torch.inference_mode():
        for _ in track(range(env.max_episode_length), "evaluation", unit="step"):
            action = torch.cat([actor(obs[i * w : (i + 1) * w]) for i, actor in enumerate(actors.values())])
            obs, reward, terminated, truncated, _ = env.step(action)
            stats.update(reward / scale, terminated | truncated, terminated)
            if on_step is not None:
                on_step(env)
    return {name: WalkerEpisodes.of(stats, slice(i * w, (i + 1) * w), env) for i, name in enumerate(actors)}


def frozen_actor(policy) -> Actor:
    """A deterministic copy of an rsl-rl ``MLPModel`` (normaliser and MLP frozen) as an actor."""
    snapshot = policy.as_jit().eval()  # copies of obs_normalizer, mlp and the deterministic head
    groups = list(policy.obs_groups)
    return lambda obs: snapshot(torch.cat([obs[g] for g in groups], dim=-1))


class _TrainView:
    """The training worlds of a :class:`RideAlongEval` env, with the env contract rsl-rl's adapter uses."""

    def __init__(self, evals: RideAlongEval):
        self._evals, self._env, self.num_envs = evals, evals.env, evals.num_train

    def __getattr__(self, name):  # scene, managers, step_dt, cfg ... of the full env
        return getattr(self._env, name)

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self._env.episode_length_buf[: self.num_envs]  # a view: writes reach the env

    @property
    def obs(self) -> TensorDict | None:
        return None if self._env.obs is None else self._env.obs[: self.num_envs]

    @property
    def record_final_obs(self) -> bool:
        """The env's switch (an off-policy runner's collector sets it), not an attribute of the view."""
        return self._env.record_final_obs

    @record_final_obs.setter
    def record_final_obs(self, value: bool) -> None:
        self._env.record_final_obs = value

    def reset(self, seed: int | None = None):
        obs, extras = self._env.reset(seed)
        self._evals.on_reset()
        return obs[: self.num_envs], extras

    def step(self, action: torch.Tensor):
        return self._evals.step(action)


class RideAlongEval:
    """``num_groups`` groups of ``worlds_per_group`` evaluation worlds after ``num_train`` training worlds.

    :meth:`maybe_start` (once per iteration) gives a free group a frozen copy of the policy; the
    group's worlds are timed out at the next step, run one full episode each, and the group's
    :class:`WalkerEpisodes` land in :attr:`results` as ``(iteration, episodes)``. The learner gets the
    training worlds' slices of every output; only ``extras["log"]`` (the managers' episode
    averages, for logging) still covers all worlds.
    """

    def __init__(self, env, num_train: int, num_groups: int, worlds_per_group: int, interval: int = 2):
        if env.num_envs != num_train + num_groups * worlds_per_group:
            raise ValueError(
                f"RideAlongEval: env has {env.num_envs} worlds; expected num_train + num_groups * worlds_per_group"
                f" = {num_train + num_groups * worlds_per_group}"
            )
        self.env, self.num_train, self.interval = env, num_train, interval
        self.groups = [slice(num_train + g * worlds_per_group, num_train + (g + 1) * worlds_per_group) for g in range(num_groups)]
        self._actors: list[Actor | None] = [None] * num_groups
        self._iteration = [-1] * num_groups
        self._pending = [False] * num_groups
        self._stats = _first_episodes(env)
        self.results: list[tuple[int, WalkerEpisodes]] = []
        self._scale = progress_weight(env)

    def train_view(self) -> _TrainView:
        return _TrainView(self)

    def on_reset(self) -> None:
        self._stats = _first_episodes(self.env)
        self._actors = [None] * len(self.groups)

    def maybe_start(self, iteration: int, policy: torch.nn.Module | None = None,
                    snapshot: Callable[[], Actor] | None = None) -> bool:  # fmt: skip
        """Start an evaluation if ``iteration`` is due and a group is free: of an rsl-rl ``policy``
        (deterministic, frozen), or of the actor ``snapshot()`` returns (a frozen copy, taken only then)."""
        if iteration % self.interval:
            return False
        self._collect_finished()
        free = [g for g, a in enumerate(self._actors) if a is None]
        if not free:
            return False
        g = free[0]
        self._actors[g] = frozen_actor(policy) if snapshot is None else snapshot()
        self._iteration[g] = iteration
        self._pending[g] = True
        self.env.episode_length_buf[self.groups[g]] = self.env.max_episode_length - 1  # time out at the next step
        return True

    def step(self, action: torch.Tensor):
        env, n = self.env, self.num_train
        parts = [action]
        obs = env.obs
        with torch.inference_mode():
            for sl, actor in zip(self.groups, self._actors):
                parts.append(actor(obs[sl]) if actor is not None else torch.zeros(sl.stop - sl.start, action.shape[1], device=action.device))
        obs, reward, terminated, truncated, extras = env.step(torch.cat(parts))
        self._stats.update(reward / self._scale, terminated | truncated, terminated)
        for g, sl in enumerate(self.groups):
            if self._pending[g]:  # the forced time-out just reset these worlds: their episode starts now
                mask = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
                mask[sl] = True
                self._stats.start(mask)
                self._pending[g] = False
        extras = {**extras, "time_outs": extras["time_outs"][:n]}
        if "final_obs" in extras:  # an off-policy collector's true next observations
            extras["final_obs"] = extras["final_obs"][:n]
        return obs[:n], reward[:n], terminated[:n], truncated[:n], extras

    def _collect_finished(self) -> None:
        """Move the groups whose episode is over (one host sync per group) to :attr:`results`."""
        for g, sl in enumerate(self.groups):
            if self._actors[g] is None or self._pending[g] or bool(self._stats.recording[sl].any()):
                continue
            self.results.append((self._iteration[g], WalkerEpisodes.of(self._stats, sl, self.env)))
            self._actors[g] = None
        self.results.sort(key=lambda r: r[0])

    def finish(self, complete: bool = False) -> list[tuple[int, WalkerEpisodes]]:
        """The completed evaluations; running ones are dropped, or with ``complete`` run to their end first
        (the env steps on with zero actions in the training worlds, which no learner sees any more)."""
        if complete:
            running = [g for g, actor in enumerate(self._actors) if actor is not None]
            zeros = torch.zeros(self.num_train, self.env.num_actions, device=self.env.device)
            while any(self._pending[g] or bool(self._stats.recording[self.groups[g]].any()) for g in running):
                self.step(zeros)
        self._collect_finished()
        return self.results


def markdown_table(rows: list[dict], columns: dict[str, str]) -> str:
    """A GitHub-markdown table of ``rows`` (dicts); ``columns`` maps row keys to headers."""
    head = "| " + " | ".join(columns.values()) + " |"
    rule = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(_cell(row.get(key)) for key in columns) + " |" for row in rows]
    return "\n".join([head, rule, *body]) + "\n"


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1e-2 or abs(value) >= 1e4 else f"{value:.4g}"
    return "" if value is None else str(value)
