"""Demonstrations in off-policy training (``agent.demos``): a pre-filled replay buffer, demo rows in every
batch, a behaviour-cloning weight, both annealed to 0 over gradient updates.

SAC, MeanSAC and TD-MPC2 (``agents/sac``, ``agents/tdmpc2``) configure it the same way (:class:`DemosCfg`)
(:class:`~locomimic.rl.demo_config.DemosCfg`, ``agent.demos.*``) and use it through one :class:`DemoMixer`:

* :func:`prefill` writes the demonstrations into the replay buffer before the first collection; they age
  out of its ring like any other data.
* The demonstrations are also kept apart, in a replay store of their own (:attr:`DemoMixer.store`), and
  each update draws ``round(fraction(u) * batch_size)`` of its batch from it and the rest from the
  replay buffer, ``fraction`` annealing from ``batch_fraction`` to ``batch_fraction_end`` (default 0) over
  ``fraction_updates`` updates.
* ``beta(u)``, from ``bc_coef`` to 0 over ``bc_updates``, weighs ``MSE(deterministic action, demonstrated
  action)`` on the demo rows, added to the actor's loss (SAC) or the policy prior's (TD-MPC2). The rows
  are those drawn for the batch, or, once the batch holds none, a draw of their own of the same size.

Both schedules are :class:`locomimic.rl.schedule.Anneal`, the one BC-seeded PPO anneals its imitation
weight with. ``u`` counts gradient updates (SAC: critic updates). With no source, or with both weights
at 0, an update draws exactly what it drew before demonstrations existed (``tests/test_offpolicy_unchanged.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from tensordict import TensorDict

from locomimic.rl import distributed
from locomimic.rl.collector import Transition
from locomimic.rl.demo_config import DemosCfg
from locomimic.rl.demos import Demonstrations, DemoSpec, load_source
from locomimic.rl.replay import ReplayBuffer, Window
from locomimic.rl.schedule import Anneal
from locomimic.utils.config import ConfigError


def prefill(buffer: ReplayBuffer, demos: Demonstrations) -> int:
    """Write ``demos`` into ``buffer``'s env columns; returns the steps per env written.

    The worlds' trajectories are laid end to end and cut into ``buffer.num_envs`` equal pieces (the
    remainder dropped), one per column. Each world's last step and each piece's last step are marked
    ``truncated``: the step bootstraps from its true next observation, and no training window crosses a
    seam. A buffer too short keeps the newest steps.
    """
    n = buffer.num_envs
    steps = len(demos) // n
    if steps == 0:
        raise ConfigError(f"demonstrations: {len(demos)} transitions cannot fill one step of {n} envs")
    truncated = demos.truncated.clone()
    truncated[-1] = True

    def columns(x: torch.Tensor) -> torch.Tensor:  # [T, W, ...] -> [steps, n, ...]
        stream = x.transpose(0, 1).reshape(-1, *x.shape[2:])[: steps * n]  # world after world
        return stream.reshape(n, steps, *x.shape[2:]).transpose(0, 1)

    keep = slice(max(0, steps - buffer.capacity_per_env), steps)
    obs = {k: columns(v)[keep] for k, v in demos.obs.items()}
    next_obs = {k: columns(v)[keep] for k, v in demos.next_obs.items()}
    action, reward = columns(demos.action)[keep], columns(demos.reward)[keep]
    terminated, cut = columns(demos.terminated)[keep], columns(truncated)[keep]
    cut[-1] = True
    for t in range(action.shape[0]):
        buffer.add(Transition({k: v[t] for k, v in obs.items()}, action[t], reward[t],
                              {k: v[t] for k, v in next_obs.items()}, terminated[t], cut[t]))  # fmt: skip
    return action.shape[0]


def load_demos(cfg: DemosCfg, env, groups: Sequence[str], buffer: ReplayBuffer, batch_size: int,
               device: str | torch.device, generator: torch.Generator | None = None, horizon: int | None = None,
               observe: Callable[[TensorDict], None] | None = None, who: str = "") -> DemoMixer:  # fmt: skip
    """``cfg``'s demonstrations of ``env``'s observation ``groups``, read or rolled out in ``env``; with
    ``cfg.prefill``, written into ``buffer`` (each observation also through ``observe``, e.g. a runner's
    normaliser). The runner's :class:`DemoMixer` over them."""
    spec = DemoSpec.of(env, cfg.task, list(dict.fromkeys(groups)))
    demos = load_source(cfg.source, env, spec, cfg.num_transitions, cfg.obs_group, cfg.action_noise, device,
                        generator)  # fmt: skip
    if cfg.prefill:
        steps = prefill(buffer, demos)
        if observe is not None:
            for t in demos:
                observe(t.obs)
        if distributed.is_main_process():
            print(f"[{who}] {len(demos)} demonstration transitions ({demos.source or cfg.source}); "
                  f"{steps} steps per env pre-filled", flush=True)  # fmt: skip
    return DemoMixer(demos, cfg, batch_size, device, horizon)


class DemoMixer:
    """The demonstrations as a replay store of their own, and the two schedules over gradient updates."""

    def __init__(self, demos: Demonstrations, cfg: DemosCfg, batch_size: int, device: str | torch.device,
                 horizon: int | None = None):  # fmt: skip
        self.cfg = cfg
        self.batch_size = batch_size
        self.store = ReplayBuffer(demos.steps, demos.num_worlds, demos.obs_dims, demos.num_actions, device, horizon)
        for t in demos.to(device):
            self.store.add(t)
        if horizon is not None and self.store.num_windows() == 0:
            raise ConfigError(f"demonstrations ({cfg.source}): no {horizon}-step window within one episode; "
                              f"record longer episodes")  # fmt: skip
        self.fraction = Anneal(cfg.batch_fraction, cfg.fraction_updates, cfg.fraction_schedule, cfg.batch_fraction_end)
        self.beta = Anneal(cfg.bc_coef, cfg.bc_updates, cfg.bc_schedule)
        self.draw_size = round(cfg.batch_fraction * batch_size) or batch_size
        """Demo rows drawn per update while a weight is nonzero: the batch's share at update 0 (a whole
        batch when that share is 0 and only the BC term uses them)."""

    def demo_rows(self, update: int) -> int:
        """Rows of update ``update``'s batch that come from the demonstrations."""
        return min(self.draw_size, round(self.fraction(update) * self.batch_size))

    def active(self, update: int) -> bool:
        return self.demo_rows(update) > 0 or self.beta(update) > 0.0

    def sample(self, update: int, replay: ReplayBuffer,
               generator: torch.Generator | None = None) -> tuple[Transition, Transition | None, float]:  # fmt: skip
        """``(batch, behaviour-cloning rows or None, beta)`` of SAC's update ``update``."""
        if not self.active(update):
            return replay.sample(self.batch_size, generator), None, 0.0
        demo = self.store.sample(self.draw_size, generator)
        k = self.demo_rows(update)
        batch = _cat(replay.sample(self.batch_size - k, generator), _rows(demo, k)) if k else replay.sample(
            self.batch_size, generator)  # fmt: skip
        beta = self.beta(update)
        return batch, (demo if beta > 0 else None), beta

    def sample_windows(self, update: int, replay: ReplayBuffer,
                       generator: torch.Generator | None = None) -> tuple[Window, Window | None, float]:  # fmt: skip
        """The same for TD-MPC2's windows of ``horizon`` steps."""
        if not self.active(update):
            return replay.sample_windows(self.batch_size, generator), None, 0.0
        demo = self.store.sample_windows(self.draw_size, generator)
        k = self.demo_rows(update)
        if k:
            own = replay.sample_windows(self.batch_size - k, generator)
            batch = Window(torch.cat([own.obs, demo.obs[:, :k]], dim=1), torch.cat([own.action, demo.action[:, :k]], 1),
                           torch.cat([own.reward, demo.reward[:, :k]], 1),
                           torch.cat([own.terminated, demo.terminated[:, :k]], 1))  # fmt: skip
        else:
            batch = replay.sample_windows(self.batch_size, generator)
        beta = self.beta(update)
        return batch, (demo if beta > 0 else None), beta

    def metrics(self, updates: range) -> dict[str, float]:
        """The batch share and beta, means over ``updates`` (host arithmetic: no device work)."""
        n = max(1, len(updates))
        return {"demos/fraction": sum(self.demo_rows(u) for u in updates) / self.batch_size / n,
                "demos/bc_coef": sum(self.beta(u) for u in updates) / n}


def _rows(t: Transition, k: int) -> Transition:
    return Transition(t.obs[:k], t.action[:k], t.reward[:k], t.next_obs[:k], t.terminated[:k], t.truncated[:k])


def _cat(a: Transition, b: Transition) -> Transition:
    return Transition(torch.cat([a.obs, b.obs]), torch.cat([a.action, b.action]), torch.cat([a.reward, b.reward]),
                      torch.cat([a.next_obs, b.next_obs]), torch.cat([a.terminated, b.terminated]),
                      torch.cat([a.truncated, b.truncated]))  # fmt: skip
