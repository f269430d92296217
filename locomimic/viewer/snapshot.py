"""What a viewer shows of a batched env, read in one device-to-host copy per frame.

The poses of the drawn bodies in the shown worlds, the followed world's weighted reward terms and episode
length, and the velocity command of the shown worlds (velocity tasks) are gathered on the env's device into
one flat float tensor and copied to the host at once: one copy (and one sync) per frame, whatever the number
of bodies and worlds, instead of one per body or per value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class Frame:
    """One frame of the shown worlds, on the host."""

    body_pos: np.ndarray  # [W, B, 3] world frame, W shown worlds, B drawn bodies
    body_quat: np.ndarray  # [W, B, 4] wxyz
    reward_terms: np.ndarray  # [T] the followed world's weighted terms of the last step, per second
    episode_time: float  # seconds into the followed world's episode
    velocity_command: np.ndarray | None  # [W, 3] (lin_vel_x, lin_vel_y, ang_vel_z), base yaw frame


def velocity_command_term(env):
    """The env's velocity command term (a :class:`UniformVelocityCommand`), or None."""
    from locomimic.mdp.velocity_command import UniformVelocityCommand

    manager = env.command_manager
    terms = [manager.get_term(n) for n in manager.term_names]
    return next((t for t in terms if isinstance(t, UniformVelocityCommand)), None)


class SnapshotReader:
    """Reads :class:`Frame` s of ``env`` for the bodies ``body_ids`` (model body indices)."""

    def __init__(self, env, body_ids: list[int]):
        self.env = env
        self.body_ids = torch.as_tensor(body_ids, dtype=torch.long, device=env.device)
        self.num_bodies = len(body_ids)
        self.reward_names = env.reward_manager.term_names
        self.velocity = velocity_command_term(env)

    def read(self, worlds: list[int], followed: int) -> Frame:
        """The frame of ``worlds`` (world indices) now, with the reward terms of world ``followed``."""
        env, d = self.env, self.env.sim.data
        w = torch.as_tensor(worlds, dtype=torch.long, device=env.device)
        # index_select, not x[w[:, None], ids]: advanced indexing of [N, B, 4] takes milliseconds on the CPU (torch 2.13)
        parts = [d.xpos.index_select(0, w).index_select(1, self.body_ids).reshape(-1),
                 d.xquat.index_select(0, w).index_select(1, self.body_ids).reshape(-1),
                 env.reward_manager.step_reward[followed] / env.step_dt,
                 env.episode_length_buf[followed:followed + 1].to(torch.float32) * env.step_dt]
        if self.velocity is not None:
            parts.append(self.velocity.command[w].reshape(-1))
        flat = torch.cat([p.to(torch.float32) for p in parts]).cpu().numpy()  # the frame's one copy
        n, b, t = len(worlds), self.num_bodies, len(self.reward_names)
        pos, flat = flat[:n * b * 3].reshape(n, b, 3), flat[n * b * 3:]
        quat, flat = flat[:n * b * 4].reshape(n, b, 4), flat[n * b * 4:]
        terms, flat = flat[:t], flat[t:]
        return Frame(pos, quat, terms, float(flat[0]), flat[1:].reshape(n, 3) if self.velocity is not None else None)
