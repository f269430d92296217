"""Where episodes start in the motion: from the first frame, uniformly in time, adaptively, or in turn.

A start is a clip and a time in it. The clip is drawn by its weight (the dataset's relative frequency,
:mod:`locomimic.motions.dataset`); the time is placed within the clip by the mode. Adaptive sampling
(BeyondMimic's idea) splits every clip into bins of about ``bin_s`` seconds and counts the episodes
that *failed* (ended by a termination, not a time-out) in each bin, at the motion time of the failure.
The counts are averaged over env steps with an exponential moving average, smoothed so that a failure
also raises the few bins *before* it (an episode that starts shortly before the hard part learns its
lead-up), normalized within the clip, and mixed with the clip's uniform distribution so that no part
of the motion is ever forgotten:

    p(bin) = w_c * [(1 - uniform_ratio) * S f / sum_c(S f) + uniform_ratio / n_c]     (w_c / n_c when sum_c f = 0)

with ``w_c`` the normalized weight of the bin's clip ``c``, ``n_c`` its number of bins, ``sum_c`` a sum
over its bins and ``(S f)[i] = sum_j kernel_lambda ** j * f[i + j]`` over ``0 <= j < kernel_size``
within one clip. Each clip's failures move only its own bins, and the clips keep their weights. The
``sequence`` mode (evaluation) starts world ``w``'s ``k``-th episode at frame 0 of clip
``(w + k N) mod C``, so ``N`` worlds play ``C`` clips in turn, each after ``ceil(C / N)`` starts.
Everything is a tensor op on the device over worlds or bins (no loop over clips, no host sync).
"""

from __future__ import annotations

import math
from typing import Literal

import torch

SamplingMode = Literal["adaptive", "uniform", "start", "sequence"]


class MotionSampler:
    """Start ``(clip, time)`` pairs over the clips of a :class:`~locomimic.motions.MotionLibrary`.

    ``durations [C]`` are the clips' lengths [s], ``clip_weights [C]`` their relative frequencies.
    """

    def __init__(
        self,
        durations: torch.Tensor,
        clip_weights: torch.Tensor,
        mode: SamplingMode = "adaptive",
        bin_s: float = 1.0,
        kernel_size: int = 3,
        kernel_lambda: float = 0.8,
        uniform_ratio: float = 0.1,
        alpha: float = 0.001,
    ):
        if mode not in ("adaptive", "uniform", "start", "sequence"):
            raise ValueError(f"MotionCommandCfg.sampling_mode: {mode!r}; expected 'adaptive', 'uniform', 'start' "
                             f"or 'sequence'")
        if bin_s <= 0 or kernel_size < 1 or not 0.0 <= uniform_ratio <= 1.0 or not 0.0 < alpha <= 1.0:
            raise ValueError(
                "MotionCommandCfg: expected adaptive_bin_s > 0, adaptive_kernel_size >= 1, "
                f"0 <= adaptive_uniform_ratio <= 1 and 0 < adaptive_alpha <= 1; got {bin_s=}, {kernel_size=}, "
                f"{uniform_ratio=}, {alpha=}"
            )
        self.mode = mode
        self.uniform_ratio = uniform_ratio
        self.alpha = alpha
        dev = durations.device
        self.durations = durations.float()
        self.clip_weights = clip_weights.float() / clip_weights.sum()
        counts = [max(1, math.ceil(float(d) / bin_s - 1e-6)) for d in durations.tolist()]
        self.bins_per_clip = torch.tensor(counts, device=dev)  # [C]
        self.bin_offsets = torch.cumsum(self.bins_per_clip, 0) - self.bins_per_clip  # [C]
        self.bin_width = self.durations / self.bins_per_clip  # [C] seconds (0 for one-frame clips)
        self.num_bins = int(sum(counts))
        self.bin_clip = torch.repeat_interleave(torch.arange(len(counts), device=dev), self.bins_per_clip)  # [B]
        local = torch.arange(self.num_bins, device=dev) - self.bin_offsets[self.bin_clip]
        self.bin_start = local * self.bin_width[self.bin_clip]  # [B]
        self.uniform = self.clip_weights[self.bin_clip] / self.bins_per_clip[self.bin_clip]  # [B], sums to 1
        # smoothing: bin i collects lambda^j times the failures of bin i + j of the same clip, j < kernel_size
        self.kernel = [
            (j, kernel_lambda**j * (self.bin_clip[: self.num_bins - j] == self.bin_clip[j:]).float())
            for j in range(min(kernel_size, self.num_bins))
        ]
        self._bin_share = 1.0 / self.bins_per_clip[self.bin_clip].float()  # [B] a bin's share of its clip
        self._starts = torch.zeros(0, dtype=torch.long, device=dev)  # [N] starts per world so far (sequence mode)
        self.failures = torch.zeros(self.num_bins, device=dev)
        """Moving average of failures per env step, per bin."""
        self._new_failures = torch.zeros(self.num_bins, device=dev)
        self._probabilities = torch.zeros(self.num_bins, device=dev)
        self._probabilities_version = -1  # failures._version that _probabilities was computed from

    def bin_of(self, clip_ids: torch.Tensor, times: torch.Tensor) -> torch.Tensor:
        """Flat bin index ``[N]`` of motion times ``times [N]`` in clips ``clip_ids [N]``."""
        width = self.bin_width[clip_ids]
        local = torch.where(width > 0, times / width.clamp_min(1e-9), torch.zeros_like(times)).floor().long()
        return self.bin_offsets[clip_ids] + torch.minimum(local.clamp_min(0), self.bins_per_clip[clip_ids] - 1)

    def record_failures(self, clip_ids: torch.Tensor, times: torch.Tensor, failed: torch.Tensor) -> None:
        """Count the worlds where ``failed [N]`` (bool) is set, in the bin of their motion time."""
        self._new_failures.index_add_(0, self.bin_of(clip_ids, times), failed.float())

    def step(self) -> None:
        """Fold this env step's failures into the moving average (once per env step)."""
        self.failures.mul_(1.0 - self.alpha).add_(self._new_failures, alpha=self.alpha)
        self._new_failures.zero_()

    def probabilities(self) -> torch.Tensor:
        """``[B]`` start-bin distribution of the current mode (sums to 1); in adaptive mode a buffer that
        later calls overwrite in place (``clone()`` to keep it)."""
        if self.mode != "adaptive":
            return self.uniform
        # several readers per env step (resets, restarts, the entropy metric); recompute only after the
        # failures changed (torch bumps a tensor's _version on every in-place write)
        if self._probabilities_version == self.failures._version:
            return self._probabilities
        smoothed = torch.zeros_like(self.failures)
        for j, weight in self.kernel:
            smoothed[: self.num_bins - j] += weight * self.failures[j:]
        clip_total = torch.zeros_like(self.clip_weights).index_add_(0, self.bin_clip, smoothed)[self.bin_clip]  # [B]
        adaptive = smoothed / clip_total.clamp_min(1e-12)  # within each clip
        within = (1.0 - self.uniform_ratio) * adaptive + self.uniform_ratio * self._bin_share
        mixed = self.clip_weights[self.bin_clip] * within
        torch.where(clip_total > 0, mixed, self.uniform, out=self._probabilities)  # in place: read by recorded steps
        self._probabilities_version = self.failures._version
        return self._probabilities

    def entropy(self) -> torch.Tensor:
        """Entropy of :meth:`probabilities`, normalized to [0, 1] (1 = uniform over bins); device scalar."""
        p = self.probabilities()
        h = -(p * (p + 1e-12).log()).sum()
        return h / math.log(self.num_bins) if self.num_bins > 1 else torch.ones_like(h)

    def rewind(self) -> None:
        """The sequence mode starts over (world ``w``'s next start is clip ``w mod C``)."""
        self._starts.zero_()  # in place: a recorded step holds the buffer

    def sample(self, n: int, env_mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` start points: ``clip_ids [n]`` (long) and ``times [n]`` seconds, for the worlds of
        ``env_mask [n]`` (default all; the sequence mode counts their starts, the others ignore it)."""
        dev = self.durations.device
        if self.mode == "sequence":
            if self._starts.shape[0] != n:  # the first start (eager, before any recorded step)
                self._starts = torch.zeros(n, dtype=torch.long, device=dev)
            clip_ids = (torch.arange(n, device=dev) + self._starts * n) % len(self.durations)
            self._starts += 1 if env_mask is None else env_mask.long()
            return clip_ids, torch.zeros(n, device=dev)
        if self.mode == "start":
            clip_ids = torch.multinomial(self.clip_weights, n, replacement=True)
            return clip_ids, torch.zeros(n, device=dev)
        bins = torch.multinomial(self.probabilities(), n, replacement=True)
        clip_ids = self.bin_clip[bins]
        times = self.bin_start[bins] + torch.rand(n, device=dev) * self.bin_width[clip_ids]
        return clip_ids, torch.minimum(times, self.durations[clip_ids])
