"""The rollout interface: step any locomimic env with any actor, batched over all worlds.

Every runner consumes the same :class:`Transition` stream: PPO's rollout storage and the replay
buffer of SAC, MeanSAC and TD-MPC2 (:mod:`locomimic.rl.replay`). ``next_obs`` is the true last observation of an episode
that ended at this step (the env computes it before auto-reset), so time-outs can bootstrap.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import torch
from tensordict import TensorDict

Actor = Callable[[TensorDict], torch.Tensor]


@dataclass
class Transition:
    obs: TensorDict  # groups of [num_envs, dim]
    action: torch.Tensor  # [num_envs, num_actions]
    reward: torch.Tensor  # [num_envs]
    next_obs: TensorDict  # true next observation (pre-reset where the episode ended)
    terminated: torch.Tensor  # [num_envs] bool: a terminal state, no bootstrap
    truncated: torch.Tensor  # [num_envs] bool: time limit, bootstrap from next_obs


class EpisodeStats:
    """Running return and length per env; finished episodes accumulate on the device, read once per log.

    ``nan_resets`` is the env's counter of worlds reset for a non-finite state
    (:attr:`ManagerBasedRlEnv.nan_resets`); :meth:`pop` then reports how many since its last call.
    ``summary`` (the env's :meth:`~ManagerBasedRlEnv.log_summary`) adds its figures to :meth:`pop`'s.

    With ``record_first``, it also keeps, per world, the first episode finished since :meth:`start`
    (an evaluation's bookkeeping): :attr:`first_return`, :attr:`first_length`, :attr:`first_terminated`
    (it ended in a terminal state, not at the time limit); :attr:`recording` marks the worlds whose
    first episode still runs. Nothing here syncs with the host but :meth:`pop`.
    """

    def __init__(self, num_envs: int, device: torch.device | str, nan_resets: torch.Tensor | None = None,
                 record_first: bool = False, summary: Callable[[], dict[str, float]] | None = None):
        self.ret = torch.zeros(num_envs, device=device)
        self.length = torch.zeros(num_envs, device=device)
        self._sum_ret = torch.zeros((), device=device)
        self._sum_len = torch.zeros((), device=device)
        self._count = torch.zeros((), device=device)
        self._nan_resets = nan_resets
        self._nan_seen = 0.0 if nan_resets is None else float(nan_resets)
        self._summary = summary
        self.record_first = record_first
        if record_first:
            self.recording = torch.zeros(num_envs, dtype=torch.bool, device=device)  # [N]
            self.first_return = torch.zeros(num_envs, device=device)  # [N]
            self.first_length = torch.zeros(num_envs, device=device)  # [N] env steps
            self.first_terminated = torch.zeros(num_envs, dtype=torch.bool, device=device)  # [N]

    def start(self, mask: torch.Tensor) -> None:
        """Episodes of the worlds in ``mask`` [N] bool start now: their running sums restart and their
        first-episode records are cleared (``record_first``)."""
        self.ret.masked_fill_(mask, 0.0)
        self.length.masked_fill_(mask, 0.0)
        if self.record_first:
            self.recording |= mask
            self.first_return.masked_fill_(mask, 0.0)
            self.first_length.masked_fill_(mask, 0.0)
            self.first_terminated &= ~mask

    def update(self, reward: torch.Tensor, done: torch.Tensor, terminated: torch.Tensor | None = None) -> None:
        """One env step: ``reward`` [N], ``done`` [N] bool (episode over), ``terminated`` [N] bool (by a
        terminal state; needed with ``record_first``)."""
        self.ret += reward
        self.length += 1
        if self.record_first:
            first = self.recording & done
            torch.where(first, self.ret, self.first_return, out=self.first_return)  # in place: no allocation per step
            torch.where(first, self.length, self.first_length, out=self.first_length)
            self.first_terminated |= first & terminated
            self.recording &= ~done
        d = done.float()
        self._sum_ret += (self.ret * d).sum()
        self._sum_len += (self.length * d).sum()
        self._count += d.sum()
        self.ret *= 1 - d
        self.length *= 1 - d

    def pop(self) -> dict[str, float]:
        """Means over episodes finished since the last call (host syncs); no means if none finished."""
        count = float(self._count)
        out = {}
        if count > 0:
            out = {"episode/return": float(self._sum_ret) / count, "episode/length": float(self._sum_len) / count}
        out["episode/count"] = count
        if self._nan_resets is not None:
            total = float(self._nan_resets)
            out["sim/nan_resets"] = total - self._nan_seen
            self._nan_seen = total
        if self._summary is not None:
            out.update(self._summary())
        self._sum_ret.zero_(), self._sum_len.zero_(), self._count.zero_()
        return out


class Collector:
    """Steps ``env`` with ``actor`` and yields batched transitions; tracks episode statistics.

    ``env`` is a :class:`locomimic.envs.ManagerBasedRlEnv` (or anything with its ``reset`` / ``step``
    contract); the collector switches on the env's final-observation recording.
    """

    def __init__(self, env, actor: Actor | None = None):
        self.env = env
        self.actor = actor
        env.record_final_obs = True
        self.obs, _ = env.reset()
        self.stats = EpisodeStats(env.num_envs, env.device, getattr(env, "nan_resets", None),
                                  summary=getattr(env, "log_summary", None))
        self.extras: dict = {}

    def step(self, action: torch.Tensor | None = None) -> Transition:
        if action is None:
            if self.actor is None:
                raise ValueError("Collector.step needs an action or an actor")
            action = self.actor(self.obs)
        obs = self.obs
        next_obs, reward, terminated, truncated, extras = self.env.step(action)
        self.stats.update(reward, terminated | truncated)
        self.extras = extras
        self.obs = next_obs
        return Transition(obs, action, reward, extras["final_obs"], terminated, truncated)

    def rollout(self, num_steps: int) -> Iterator[Transition]:
        for _ in range(num_steps):
            yield self.step()
