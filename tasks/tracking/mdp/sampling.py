"""Where episodes start in the motion: from the first frame, uniformly in time, or adaptively.

Adaptive sampling (BeyondMimic's idea) splits every clip into bins of about ``bin_s`` seconds and
counts the episodes that *failed* (ended by a termination, not a time-out) in each bin, at the
motion time of the failure. The counts are averaged over env steps with an exponential moving
average, smoothed so that a failure also raises the few bins *before* it (an episode that starts
shortly before the hard part learns its lead-up), normalized, and mixed with the uniform
distribution so that no part of the motion is ever forgotten:

    p = (1 - uniform_ratio) * S f / sum(S f) + uniform_ratio * p_uniform     (p_uniform when f = 0)

with ``(S f)[i] = sum_j kernel_lambda ** j * f[i + j]`` over ``0 <= j < kernel_size`` within one clip. Everything is
a tensor op on the device: no host sync, whatever the number of failures.
"""

from __future__ import annotations

import math
from typing import Literal

import torch

SamplingMode = Literal["adaptive", "uniform", "start"]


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
        if mode not in ("adaptive", "uniform", "start"):
            raise ValueError(f"MotionCommandCfg.sampling_mode: {mode!r}; expected 'adaptive', 'uniform' or 'start'")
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
        total = smoothed.sum()
        adaptive = smoothed / total.clamp_min(1e-12)
        mixed = (1.0 - self.uniform_ratio) * adaptive + self.uniform_ratio * self.uniform
        torch.where(total > 0, mixed, self.uniform, out=self._probabilities)  # in place: read by recorded steps
        self._probabilities_version = self.failures._version
        return self._probabilities

    def entropy(self) -> torch.Tensor:
        """Entropy of :meth:`probabilities`, normalized to [0, 1] (1 = uniform over bins); device scalar."""
        p = self.probabilities()
        h = -(p * (p + 1e-12).log()).sum()
        return h / math.log(self.num_bins) if self.num_bins > 1 else torch.ones_like(h)

    def sample(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` start points: ``clip_ids [n]`` (long) and ``times [n]`` seconds."""
        dev = self.durations.device
        if self.mode == "start":
            clip_ids = torch.multinomial(self.clip_weights, n, replacement=True)
            return clip_ids, torch.zeros(n, device=dev)
        bins = torch.multinomial(self.probabilities(), n, replacement=True)
        clip_ids = self.bin_clip[bins]
        times = self.bin_start[bins] + torch.rand(n, device=dev) * self.bin_width[clip_ids]
        return clip_ids, torch.minimum(times, self.durations[clip_ids])
