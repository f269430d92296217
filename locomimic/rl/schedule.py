"""The one annealed weight of the project: a value that starts at ``start`` and reaches 0 after ``duration`` steps.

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
    """``start`` at step 0, exactly 0 from step ``duration`` on.

    ``linear``: ``start (1 - t / T)``; ``exponential``: ``start exp(-5 t / T)`` (1 % of ``start`` left just
    before ``T``). ``duration = 0`` or ``start = 0`` is 0 throughout.
    """

    start: float
    duration: int
    shape: Literal["linear", "exponential"] = "linear"

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"schedule: expected 'linear' or 'exponential', got {self.shape!r}")
        if self.start < 0 or self.duration < 0:
            raise ValueError(f"schedule: the start value and the duration must be >= 0, got {self.start}, {self.duration}")

    def __call__(self, step: int) -> float:
        if step >= self.duration or self.start == 0.0:
            return 0.0
        frac = step / self.duration
        return self.start * (1.0 - frac if self.shape == "linear" else math.exp(-5.0 * frac))
