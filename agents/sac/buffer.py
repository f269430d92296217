"""Replay buffer on the training device: per-env ring storage, uniform sampling of large batches.

Every env writes at the same ring index each step, so the filled part is a contiguous block of
slots shared by all envs and the write pointer lives on the host: ``add`` and ``sample`` never wait
for the device.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from locomimic.rl import Transition


class ReplayBuffer:
    """``capacity_per_env`` most recent transitions of each of ``num_envs`` envs.

    Storage is ``[capacity_per_env, num_envs, ...]``: observation groups (a TensorDict, also for the
    next observation), actions, rewards and the terminated / truncated flags. Observations are
    stored raw; normalisation happens where they are used, with the current statistics.
    """

    def __init__(
        self,
        capacity_per_env: int,
        num_envs: int,
        obs_dims: dict[str, int],
        num_actions: int,
        device: str | torch.device = "cpu",
    ):
        self.capacity_per_env = capacity_per_env
        self.num_envs = num_envs
        self.device = torch.device(device)
        shape = (capacity_per_env, num_envs)

        def obs_storage() -> TensorDict:
            groups = {k: torch.zeros(*shape, d, device=self.device) for k, d in obs_dims.items()}
            return TensorDict(groups, batch_size=shape, device=self.device)

        self.obs = obs_storage()  # groups of [capacity, num_envs, dim]
        self.next_obs = obs_storage()
        self.action = torch.zeros(*shape, num_actions, device=self.device)  # [capacity, num_envs, A]
        self.reward = torch.zeros(shape, device=self.device)  # [capacity, num_envs]
        self.terminated = torch.zeros(shape, dtype=torch.bool, device=self.device)
        self.truncated = torch.zeros(shape, dtype=torch.bool, device=self.device)
        self._ptr = 0  # next ring slot to write
        self._size = 0  # filled slots per env

    def __len__(self) -> int:
        """Transitions stored over all envs."""
        return self._size * self.num_envs

    @property
    def steps_per_env(self) -> int:
        """Filled slots per env (batched steps stored, at most ``capacity_per_env``)."""
        return self._size

    def add(self, t: Transition) -> None:
        """Store one batched step of all envs, overwriting the oldest slot once full."""
        i = self._ptr
        for key in self.obs.keys():
            self.obs[key][i] = t.obs[key]
            self.next_obs[key][i] = t.next_obs[key]
        self.action[i] = t.action
        self.reward[i] = t.reward
        self.terminated[i] = t.terminated
        self.truncated[i] = t.truncated
        self._ptr = (i + 1) % self.capacity_per_env
        self._size = min(self._size + 1, self.capacity_per_env)

    def sample(self, batch_size: int, generator: torch.Generator | None = None) -> Transition:
        """``batch_size`` transitions drawn uniformly (with replacement) from the filled slots.

        The result is a :class:`Transition` with a flat batch dimension ``[batch_size, ...]``.
        """
        if self._size == 0:
            raise RuntimeError("ReplayBuffer.sample: the buffer is empty; add transitions first")
        # Slot-major storage flattens to [capacity * num_envs]; the filled slots 0.._size-1 are
        # exactly its first _size * num_envs rows, whether or not the ring has wrapped.
        flat = torch.randint(self._size * self.num_envs, (batch_size,), generator=generator, device=self.device)

        def take(x):
            return x.view(-1, *x.shape[2:])[flat]

        return Transition(
            obs=self.obs.view(-1)[flat],
            action=take(self.action),
            reward=take(self.reward),
            next_obs=self.next_obs.view(-1)[flat],
            terminated=take(self.terminated),
            truncated=take(self.truncated),
        )

    def memory_bytes(self) -> int:
        """Bytes held by the storage tensors (the full capacity, allocated up front)."""
        tensors = [*self.obs.values(), *self.next_obs.values()]
        tensors += [self.action, self.reward, self.terminated, self.truncated]
        return sum(x.numel() * x.element_size() for x in tensors)
