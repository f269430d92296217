"""The settings of ``locomimic-train``: their schema, defaults and the checks of their values.

:class:`TrainSettings` is the one home of the top-level settings (``conf/train.yaml`` adds the agent
and logger groups and Hydra's own settings): it is stored as Hydra's ``train_settings`` node, and which
settings belong to one invocation rather than to the run (:data:`PER_INVOCATION`) and which env
settings fall back to the task's values when null (:data:`TASK_DEFAULT_ENV`) are read from it.

Hydra gets the node untyped: the commands check every value themselves, before any work, with a
message naming the setting and what it accepts (:func:`int_setting`, :func:`resolve_device`).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any

from locomimic.utils.config import ConfigError


def _per_invocation(default: Any) -> Any:
    """A setting of one ``locomimic-train`` call, not of the run: a resumed run takes it anew from the
    command line, and the run's config hash leaves it out."""
    return field(default=default, metadata={"per_invocation": True})


@dataclass(kw_only=True)
class EnvSettings:
    """``env.*``: the env settings every task has; null keeps the task's own value. Any other field of
    the task's env config is set with ``+env.<path>=value`` (checked against it)."""

    num_envs: int | None = None
    """Parallel worlds (null: the task's default)."""
    episode_length_s: float | None = None
    """Episode time limit in seconds (null: the task's)."""


@dataclass(kw_only=True)
class TrainSettings:
    """``locomimic-train task=Cartpole agent=ppo env.num_envs=64 iterations=100``."""

    task: str = "Cartpole"
    """A registered task (``locomimic-tasks`` lists them)."""
    device: str = _per_invocation("auto")
    """``auto`` (CUDA where there is one), ``cpu``, ``cuda`` or ``cuda:N``."""
    seed: int = 0
    """Seed of the env and the runner (rank ``r`` under ``torchrun``: ``seed + r``)."""
    iterations: int = _per_invocation(100)
    """Learning iterations of this invocation."""
    time_limit_min: float | None = _per_invocation(None)
    """Stop earlier after this many minutes of training (checkpoint and export as at the end)."""
    resume: bool = _per_invocation(False)
    """Continue the latest run of the task and agent (or ``run_dir``) from its last checkpoint."""
    run_dir: str | None = _per_invocation(None)
    """The run folder ``resume=true`` continues (default: the newest of the task and agent)."""
    runs_root: str = _per_invocation("runs")
    """Where run folders go: ``<runs_root>/<task>/<agent>/<time>-<config hash>/``."""
    export_onnx: bool = True
    """Write ``policy.onnx`` (parity-checked) at the end."""
    torch_threads: Any = _per_invocation("auto")
    """CPU threads of torch: ``auto`` (1: measured fastest at CPU scale, see docs/performance.md), ``all``
    or a number."""
    env: EnvSettings = field(default_factory=EnvSettings)
    """The env settings every task has (see :class:`EnvSettings`)."""


PER_INVOCATION = tuple(f.name for f in dataclasses.fields(TrainSettings) if f.metadata.get("per_invocation"))
"""Top-level settings of one ``locomimic-train`` call, not of the run (a resumed run takes them anew)."""

TASK_DEFAULT_ENV = tuple(f.name for f in dataclasses.fields(EnvSettings))
"""``env.*`` settings whose null means the task's own value (not recorded with the run when null)."""


def check_device_name(device: Any) -> str:
    """``device`` if it is spelled as a device (``auto``, ``cpu``, ``cuda``, ``cuda:N``); no import of torch."""
    if not isinstance(device, str) or not re.fullmatch(r"auto|cpu|cuda(:\d+)?", device):
        raise ConfigError(f"device={device!r}: expected auto, cpu, cuda or cuda:<index>")
    return device


def resolve_device(device: Any) -> str:
    """``auto`` -> ``cuda`` where there is one, else ``cpu``; ``cpu``, ``cuda`` and ``cuda:N`` as given if present."""
    check_device_name(device)
    import torch

    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device={device!r}: CUDA is not available on this machine (use device=cpu)")
    if device.startswith("cuda:") and int(device[5:]) >= torch.cuda.device_count():
        n = torch.cuda.device_count()
        raise ConfigError(f"device={device!r}: this machine has {n} CUDA device(s), cuda:0 to cuda:{n - 1}")
    return device


def int_setting(name: str, value: Any, minimum: int) -> int:
    """``value`` of the setting ``name`` when it is an integer >= ``minimum``; else a ConfigError naming both."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        accepted = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise ConfigError(f"{name}={value!r}: expected {accepted}")
    return value
