"""Commands given to a deployed policy from the command line: a velocity, constant or as a schedule of timed values.

``--command vx=0.5,vy=0,wz=0.3`` holds one command for the whole episode; ``--command schedule.yaml`` (or ``.csv``)
changes it over time. A schedule is a list of entries, each with its start time ``t`` [s] and the values, held until
the next entry's time (piecewise constant, as the training command is between its resamples)::

    # schedule.yaml                     # schedule.csv
    - {t: 0.0, vx: 0.0}                 t,vx,vy,wz
    - {t: 2.0, vx: 0.8}                 0.0,0.0,0,0
    - {t: 6.0, vx: 0.5, wz: 0.5}        2.0,0.8,0,0

Keys are the command's column names (``lin_vel_x``, ``lin_vel_y``, ``ang_vel_z``) or their short forms ``vx``, ``vy``,
``wz``; a column an entry leaves out is 0. Everything is checked before the policy is loaded, and a bad value fails
in one line naming the file, the entry and the field. Nothing here imports mujoco, onnxruntime or torch.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from locomimic.utils.config import ConfigError

VELOCITY_NAMES = ("lin_vel_x", "lin_vel_y", "ang_vel_z")
"""The velocity command's columns (``locomimic.mdp.velocity_command.COMMAND_NAMES``)."""
SHORT_NAMES = {"vx": "lin_vel_x", "vy": "lin_vel_y", "wz": "ang_vel_z"}
SCHEDULE_SUFFIXES = (".yaml", ".yml", ".csv")


@dataclass(frozen=True)
class CommandSchedule:
    """Piecewise-constant command values: ``values[k]`` from ``times[k]`` on; :meth:`at` gives the one at a time."""

    source: str
    """Where it came from: the ``--command`` string or the file's path."""
    times: np.ndarray  # [K] start times [s], increasing, the first 0
    values: np.ndarray  # [K, C] in the order of ``names``
    names: tuple[str, ...] = VELOCITY_NAMES

    def at(self, t: float) -> np.ndarray:
        """The command ``[C]`` at time ``t`` [s] (the last entry that started at or before ``t``)."""
        k = int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1
        return self.values[max(k, 0)].copy()

    def checked_against(self, names: list[str], where: str) -> CommandSchedule:
        """The schedule for a command of columns ``names`` (the policy's ``command_layout``); one that names
        others fails naming ``where``."""
        if list(names) != list(self.names):
            raise ConfigError(f"--command {self.source}: {where} has the columns {list(names)}, the schedule gives "
                              f"{list(self.names)}")  # fmt: skip
        return self


def parse_command(spec: str, names: tuple[str, ...] = VELOCITY_NAMES) -> CommandSchedule:
    """``--command``'s argument: ``key=value,...`` (held for the whole episode) or a schedule file."""
    if "=" in spec:
        values = _entry(_pairs(spec), names, f"--command {spec!r}")
        return CommandSchedule(spec, np.zeros(1), values[None], names)
    path = Path(spec)
    if path.suffix.lower() not in SCHEDULE_SUFFIXES:
        raise ConfigError(f"--command {spec!r}: expected key=value pairs (e.g. vx=0.5,vy=0,wz=0.3) or a schedule "
                          f"file ({', '.join(SCHEDULE_SUFFIXES)})")  # fmt: skip
    if not path.is_file():
        raise ConfigError(f"--command {spec}: no such file")
    rows = _csv_rows(path) if path.suffix.lower() == ".csv" else _yaml_rows(path)
    if not rows:
        raise ConfigError(f"{path}: the schedule has no entries")
    times, values = [], []
    for k, row in enumerate(rows):
        where = f"{path}: entry {k}"
        if "t" not in row:
            raise ConfigError(f"{where}: field 't' (its start time [s]) is missing")
        t = _number(row.pop("t"), f"{where}: field 't'")
        if k == 0 and t != 0.0:
            raise ConfigError(f"{where}: field 't' is {t:g}, expected the first entry at 0")
        if k > 0 and not t > times[-1]:
            raise ConfigError(f"{where}: field 't' is {t:g}, expected later than the entry before ({times[-1]:g})")
        times.append(t)
        values.append(_entry(row, names, where))
    return CommandSchedule(str(path), np.array(times), np.stack(values), names)


def _pairs(spec: str) -> list[tuple[str, str]]:
    out = []
    for part in spec.split(","):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--command {spec!r}: {part!r} is not key=value (e.g. vx=0.5,vy=0,wz=0.3)")
        out.append((key.strip(), value.strip()))
    return out


def _entry(items, names: tuple[str, ...], where: str) -> np.ndarray:
    """One command ``[C]`` from ``(column or short name, number)`` pairs (or a mapping); columns left out are 0."""
    values = dict.fromkeys(names, 0.0)
    seen: set[str] = set()
    for key, raw in items.items() if isinstance(items, dict) else items:
        name = SHORT_NAMES.get(str(key), str(key))
        if name not in values:
            short = [k for k, v in SHORT_NAMES.items() if v in names]
            raise ConfigError(f"{where}: unknown field {key!r}, expected one of {list(names) + short} (or 't' in a "
                              f"schedule file)")  # fmt: skip
        if name in seen:
            raise ConfigError(f"{where}: field {key!r} is given twice")
        seen.add(name)
        values[name] = _number(raw, f"{where}: field {key!r}")
    return np.array([values[n] for n in names])


def _number(raw, where: str) -> float:
    try:
        x = float(raw)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {raw!r} is not a number") from None
    if not math.isfinite(x):
        raise ConfigError(f"{where}: {raw!r} is not finite")
    return x


def _yaml_rows(path: Path) -> list[dict]:
    import yaml

    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not YAML ({' '.join(str(e).split())})") from None
    if isinstance(data, dict) and set(data) == {"commands"}:
        data = data["commands"]
    if not isinstance(data, list) or not all(isinstance(row, dict) for row in data):
        raise ConfigError(f"{path}: expected a list of entries like {{t: 0.0, vx: 0.5}} (or 'commands:' holding one)")
    return [dict(row) for row in data]


def _csv_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        lines = [line for line in f if line.strip() and not line.lstrip().startswith("#")]
    reader = csv.reader(lines)
    header = [h.strip() for h in next(reader, [])]
    rows = []
    for k, cells in enumerate(reader):
        if len(cells) != len(header):
            raise ConfigError(f"{path}: entry {k} has {len(cells)} values, the header {header} names {len(header)}")
        rows.append(dict(zip(header, (c.strip() for c in cells))))
    return rows
