"""Atomic checkpoints that say what they hold.

A crash mid-write never leaves a truncated file where a good one was, and every checkpoint carries a
*signature* (the agent that wrote it, the env's observation and action widths), so a checkpoint of
another agent or task is refused naming both sides instead of reading as a damaged file.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from locomimic.utils.files import atomic_open

if TYPE_CHECKING:
    import torch

_CKPT = re.compile(r"model_(\d+)\.pt$")


class CheckpointMismatch(ValueError):
    """A readable checkpoint written by another agent, or for an env of other observation / action widths."""


def signature(agent: str, env: Any) -> dict:
    """What a checkpoint must match to be loaded: ``{"agent", "obs": {group: width}, "actions": width}``."""
    return {"agent": agent, "obs": dict(env.observation_dims), "actions": int(env.num_actions)}


def describe(sig: dict) -> str:
    """``sac (obs actor 4, critic 5; actions 1)``."""
    obs = ", ".join(f"{k} {v}" for k, v in sig.get("obs", {}).items())
    return f"{sig.get('agent', '?')} (obs {obs or '?'}; actions {sig.get('actions', '?')})"


def _guess_signature(state: dict) -> dict | None:
    """The agent of a checkpoint written before signatures, from the keys each runner saves."""
    if "signature" in state:
        return state["signature"]
    if "actor_state_dict" in state:
        return {"agent": "ppo"}
    if "algorithm" in state and "cfg" in state:
        return {"agent": "meansac" if state["cfg"].get("mean_q") else "sac"}
    if "model" in state and "agent" in state:
        return {"agent": "tdmpc2"}
    return None


def check_signature(state: dict, expected: dict, path: Path) -> None:
    """Raise :class:`CheckpointMismatch` when ``state`` was written by another agent or for other widths
    (compared where both sides record them: checkpoints written before signatures name only their agent)."""
    found = _guess_signature(state)
    if found is None:
        return
    same_agent = found.get("agent") == expected.get("agent")
    same_widths = all(found[k] == expected[k] for k in ("obs", "actions") if k in found and k in expected)
    if not (same_agent and same_widths):
        raise CheckpointMismatch(f"checkpoint {path} was written by {describe(found)}; this run is "
                                 f"{describe(expected)}")


def save_checkpoint(state: dict, path: str | Path, sig: dict | None = None) -> Path:
    """``torch.save`` to a temporary file in the same folder, fsync, then rename over ``path``; ``sig``
    (see :func:`signature`) is stored with the state."""
    import torch

    if sig is not None:
        state = {**state, "signature": sig}
    with atomic_open(path, "wb") as f:
        torch.save(state, f)
    return Path(path)


def load_checkpoint(path: str | Path, map_location: str | torch.device | None = None, required: Sequence[str] = (),
                    kind: str = "locomimic", sig: dict | None = None) -> dict:
    """The state saved at ``path``; a file that is not one (unreadable, not a dict, lacking a ``required``
    key) is a ValueError saying what it lacks and that it is no ``kind`` checkpoint, one of another agent
    or env widths than ``sig`` a :class:`CheckpointMismatch` naming both."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        state = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as e:  # a foreign or corrupt file: say which
        raise ValueError(f"checkpoint {path} could not be read: {e}") from e
    if sig is not None and isinstance(state, dict):
        check_signature(state, sig, path)
    if not required:
        return state
    expected = f"expected a dict with {', '.join(required)}"
    if not isinstance(state, dict):
        raise ValueError(f"checkpoint {path} is not a {kind} checkpoint: it holds a {type(state).__name__}, {expected}")
    missing = [k for k in required if k not in state]
    if missing:
        keys = ", ".join(map(str, list(state)[:8])) + (", ..." if len(state) > 8 else "")
        raise ValueError(f"checkpoint {path} is not a {kind} checkpoint: it lacks {', '.join(missing)} "
                         f"(its keys: {keys or 'none'})")
    return state


def checkpoints(run_dir: str | Path) -> list[Path]:
    """The ``model_<iteration>.pt`` files of ``run_dir``, oldest iteration first."""
    found = [(int(m.group(1)), p) for p in Path(run_dir).glob("model_*.pt") if (m := _CKPT.search(p.name))]
    return [p for _, p in sorted(found)]


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The ``model_<iteration>.pt`` with the highest iteration in ``run_dir``, or None."""
    found = checkpoints(run_dir)
    return found[-1] if found else None
