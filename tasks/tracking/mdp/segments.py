"""Clip segments: each world's time on one clip of a motion dataset, and the per-clip statistics of them.

A *segment* runs from a world's start point on a clip to the end of its episode or of the clip (an
episode longer than its clip plays several). :class:`ClipSegments` records, every env step, the
segments that ended in it (``ended``, ``failed``, ``clip``, ``steps``, ``[N]`` each, read by
``locomimic-eval``'s per-clip table) and sums them per clip on the device (one ``index_add_`` of the
worlds a step, whatever the number of clips); :meth:`ClipSegments.summary` aggregates the sums over
the clips once per logged iteration, into the same few keys for 3 clips or 1000.
"""

from __future__ import annotations

import torch


class ClipSegments:
    def __init__(self, num_envs: int, num_clips: int, device: torch.device | str):
        z = lambda dtype: torch.zeros(num_envs, dtype=dtype, device=device)  # noqa: E731
        self.ended = z(torch.bool)
        """``[N]`` the world's segment ended in this step."""
        self.failed = z(torch.bool)
        """``[N]`` by a termination (not a time-out or the clip's end)."""
        self.clip = z(torch.long)
        """``[N]`` the clip of the ended segment."""
        self.steps = z(torch.long)
        """``[N]`` its env steps."""
        self._episode_ended, self._episode_failed = z(torch.bool), z(torch.bool)  # by end_episodes, until step
        self._episode_clip, self._episode_steps = z(torch.long), z(torch.long)
        self.per_clip = torch.zeros(num_clips, 3, device=device)
        """Per clip since the last :meth:`summary`: segments ended, their seconds, their failures."""

    def end_episodes(self, env_mask: torch.Tensor, failed: torch.Tensor, clip_ids: torch.Tensor,
                     steps: torch.Tensor) -> None:
        """The episodes of ``env_mask`` end (``failed`` by a termination) on ``clip_ids`` after ``steps``
        steps on them; recorded as ended segments at the next :meth:`step`."""
        self._episode_ended |= env_mask
        torch.where(env_mask, failed, self._episode_failed, out=self._episode_failed)
        torch.where(env_mask, clip_ids, self._episode_clip, out=self._episode_clip)
        torch.where(env_mask, steps, self._episode_steps, out=self._episode_steps)

    def step(self, clip_done: torch.Tensor | None, clip_ids: torch.Tensor, steps: torch.Tensor, dt: float) -> None:
        """This step's ended segments: the episodes ended since the last call, and the worlds of
        ``clip_done`` whose clips ``clip_ids`` ran out after ``steps`` steps; summed per clip. A segment of
        no step (the start-up reset's) does not count."""
        self.ended.copy_(self._episode_ended)
        torch.logical_and(self._episode_failed, self._episode_ended, out=self.failed)
        self.clip.copy_(self._episode_clip)
        self.steps.copy_(self._episode_steps)
        self._episode_ended.zero_()
        if clip_done is not None:
            self.ended |= clip_done
            self.failed &= ~clip_done
            torch.where(clip_done, clip_ids, self.clip, out=self.clip)
            torch.where(clip_done, steps, self.steps, out=self.steps)
        self.ended &= self.steps > 0
        e = self.ended
        rows = torch.stack((e.float(), e * self.steps * dt, (e & self.failed).float()), -1)  # [N, 3]
        self.per_clip.index_add_(0, self.clip, rows)

    def forget(self) -> None:
        """Drop the sums and the episodes recorded for the next step."""
        self.per_clip.zero_()
        self._episode_ended.zero_()

    def summary(self) -> dict[str, float]:
        """Since the last call, over the clips that ended a segment: ``clips/seen``, the mean and the
        shortest of their mean segment lengths (``clips/length_mean_s``, ``clips/length_min_s``), the mean
        and the highest of their failure rates (``clips/failure_rate_mean`` / ``_max``) and the three clips
        of the highest rates (``clips/worst{k}_id``, ``clips/worst{k}_failure_rate``). One host read."""
        stats = self.per_clip.to("cpu", copy=True)  # a copy: the buffer is zeroed next
        self.per_clip.zero_()
        seen = stats[:, 0] > 0
        if not bool(seen.any()):
            return {"clips/seen": 0.0}
        ids = seen.nonzero().squeeze(-1)
        count = stats[ids, 0]
        length, failure = stats[ids, 1] / count, stats[ids, 2] / count
        out = {
            "clips/seen": float(len(ids)),
            "clips/length_mean_s": float(length.mean()), "clips/length_min_s": float(length.min()),
            "clips/failure_rate_mean": float(failure.mean()), "clips/failure_rate_max": float(failure.max()),
        }
        worst = torch.argsort(failure, descending=True, stable=True)[:3]
        for k, i in enumerate(worst.tolist(), start=1):
            out[f"clips/worst{k}_id"] = float(ids[i])
            out[f"clips/worst{k}_failure_rate"] = float(failure[i])
        return out
