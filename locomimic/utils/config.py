"""Config plumbing: dataclass configs as plain, YAML-friendly dicts; the error a bad input raises."""

from __future__ import annotations

import dataclasses
import numbers
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable


class ConfigError(ValueError):
    """A wrong key, value or input file, named in the message; the commands print it as one line, no traceback."""


def report_error(prog: str, error: Exception) -> int:
    """Print ``prog: error: message`` to stderr and return the exit status 2 (a KeyError without its quotes)."""
    message = error.args[0] if isinstance(error, KeyError) and error.args else error
    print(f"{prog}: error: {message}", file=sys.stderr)
    return 2


_started: list[bool] = []
"""Set by :func:`command_started` once a command's body runs (Hydra has accepted its command line)."""


def command_started() -> None:
    """The first line of a ``@hydra.main`` command body: a crash after it keeps Hydra's exit status 1."""
    _started.append(True)


def run_hydra_command(hydra_main: Callable[[], None]) -> None:
    """Call a ``@hydra.main`` entry point so that a command line Hydra itself refuses (an unknown key, an
    override it cannot parse, a missing config group) exits 2 like the commands' own config errors.

    Hydra reports those before the command starts and exits 1; a command that started (its body called
    :func:`command_started`) and crashed keeps Hydra's 1, so a crash is never mistaken for a bad input.
    """
    from hydra.core.hydra_config import HydraConfig

    HydraConfig.instance().cfg = None  # set again once the command starts (cleared for a second call in-process)
    _started.clear()
    try:
        hydra_main()
    except SystemExit as e:
        if e.code == 1 and not _started:
            raise SystemExit(2) from None
        raise


def writable_folder(path: str | Path, field: str, shown: str | Path | None = None) -> Path:
    """``path`` if it is a folder this process can write in, or one it can create; nothing is left behind.

    The probe is a temporary file in the nearest existing folder, so a read-only mount, a missing
    permission or a file in the way fails here, before any work, naming ``field=shown`` (default ``path``).
    """
    p = Path(path).expanduser()
    name = f"{field}={str(path if shown is None else shown)!r}"
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{name}: {str(p)!r} is a file, expected a folder")
    existing = p
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{name}: cannot create a folder under {str(existing)!r}, a file")
    try:
        tempfile.TemporaryFile(dir=existing).close()
    except OSError as e:
        raise ConfigError(f"{name}: cannot write in {str(existing)!r} ({e.strerror or e})") from None
    return p


def cfg_to_dict(obj: Any) -> Any:
    """A YAML-friendly view of a config (functions and classes by qualified name)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: cfg_to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): cfg_to_dict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [cfg_to_dict(v) for v in obj]
    if callable(obj):
        return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"
    if isinstance(obj, str) or obj is None:
        return obj
    if isinstance(obj, bool) or ("numpy" in sys.modules and isinstance(obj, sys.modules["numpy"].bool_)):
        return bool(obj)  # (a numpy scalar exists only where numpy is imported: this module does not import it)
    if isinstance(obj, (numbers.Integral, numbers.Real)):  # numpy scalars as Python numbers: YAML writes no np.float64
        return int(obj) if isinstance(obj, numbers.Integral) else float(obj)
    return repr(obj)


class DictConfigMixin:
    """``from_dict`` / ``to_dict`` for runner config dataclasses; an unknown key fails naming it."""

    @classmethod
    def from_dict(cls, d: dict[str, Any]):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise KeyError(f"{cls.__name__}: unknown key(s) {unknown}; known keys are {sorted(known)}")
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def writable_file(path: str | Path, field: str, shown: str | Path | None = None) -> Path:
    """``path`` if this process can write a file there: not a folder, in a folder :func:`writable_folder` accepts."""
    p = Path(path).expanduser()
    if p.is_dir():
        raise ConfigError(f"{field}={str(path if shown is None else shown)!r}: {str(p)!r} is a folder, expected a file")
    writable_folder(p.parent, field, path if shown is None else shown)
    return p
