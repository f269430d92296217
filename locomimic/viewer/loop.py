"""The play loop under a live viewer: the env steps at the control rate (times the playback speed) while the
viewer's controls pause, single-step and reset it.

The viewers (:mod:`.web`, :mod:`.native`) only read the sim state and set :class:`PlayControls`; this loop
is the one place that drives the env.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

PAUSE_POLL_S = 0.02
"""While paused, the loop looks at the controls this often."""


@dataclass
class PlayControls:
    """What the viewer's controls ask of the loop (set from the viewer's threads, read by the loop)."""

    paused: bool = False
    speed: float = 1.0
    """Simulated seconds per wall-clock second (the loop runs slower when the env cannot keep up)."""
    pending_steps: int = 0
    """Single steps asked for while paused."""
    reset: bool = False
    """Reset every world at the next turn of the loop."""


class Viewer(Protocol):
    controls: PlayControls

    def show(self, sim_time: float) -> None:
        """Draw the worlds as they are now; ``sim_time``: seconds simulated since the viewer opened."""

    def is_open(self) -> bool:
        """False once the user closed the viewer (the loop then ends)."""

    def close(self) -> None: ...


def watch(env, act: Callable, viewer: Viewer, steps: int | None = None) -> dict[str, float]:
    """Step ``env`` with ``act(obs) -> action`` under ``viewer`` until it closes, ``steps`` env steps ran
    (None: no limit) or Ctrl-C / SIGTERM; returns the means over the episodes finished (:class:`EpisodeStats`)."""
    from locomimic.rl import EpisodeStats

    controls = viewer.controls
    env.eval_mode()
    obs, _ = env.reset()
    stats = EpisodeStats(env.num_envs, env.device, env.nan_resets)
    done_steps = 0
    viewer.show(0.0)
    clock = time.perf_counter()
    try:
        while viewer.is_open() and (steps is None or done_steps < steps):
            if controls.reset:
                controls.reset = False
                obs, _ = env.reset()
                stats.ret.zero_()
                stats.length.zero_()
                viewer.show(done_steps * env.step_dt)
                continue
            if controls.paused and controls.pending_steps == 0:
                time.sleep(PAUSE_POLL_S)
                clock = time.perf_counter()
                continue
            if controls.pending_steps:
                controls.pending_steps -= 1
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            stats.update(reward, terminated | truncated)
            done_steps += 1
            viewer.show(done_steps * env.step_dt)
            clock += env.step_dt / controls.speed
            ahead = clock - time.perf_counter()
            if ahead > 0:
                time.sleep(ahead)
            else:  # slower than asked: go on from now rather than rush to catch up
                clock = time.perf_counter()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return stats.pop()
