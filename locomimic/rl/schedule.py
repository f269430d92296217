"""The one annealed weight of the project: a value that starts at ``start`` and reaches ``end`` (0 unless
given) after ``duration`` steps.

Used for the imitation weight beta of BC-seeded PPO (``agents/ppo/imitation.py``, counted in PPO
iterations), and for the demonstrations' share of a batch and the behaviour-cloning weight of SAC,
MeanSAC and TD-MPC2 (:mod:`locomimic.rl.demos`, counted in gradient updates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

SHAPES = ("linear", "exponential")


@dataclass(frozen=True)
class Anneal:
    """``start`` at step 0, exactly ``end`` from step ``duration`` on.

    ``linear``: ``end + (start - end) (1 - t / T)``; ``exponential``: ``end + (start - end) exp(-5 t / T)``
    (1 % of the way left just before ``T``). ``duration = 0`` is ``end`` throughout.
    """

    start: float
    duration: int
    shape: Literal["linear", "exponential"] = "linear"
    end: float = 0.0
    """The value from ``duration`` on (a floor, e.g. the share of demonstrations a batch keeps for good)."""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"schedule: expected 'linear' or 'exponential', got {self.shape!r}")
        if self.start < 0 or self.duration < 0 or self.end < 0:
            raise ValueError(f"schedule: the start and end values and the duration must be >= 0, got {self.start}, "
                             f"{self.end}, {self.duration}")  # fmt: skip

    def __call__(self, step: int) -> float:
        if step >= self.duration or self.start == self.end:
            return self.end
        frac = step / self.duration
        return self.end + (self.start - self.end) * (1.0 - frac if self.shape == "linear" else math.exp(-5.0 * frac))
