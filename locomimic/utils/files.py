"""Writes that never leave a half-written file: a temporary file in the same folder, fsync, rename.

A full disk or a kill mid-write leaves the old file (or none) where the new one was going; the error
is one :class:`~locomimic.utils.config.ConfigError` line naming the path and the cause.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from locomimic.utils.config import ConfigError


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """``open(path, mode)`` on a temporary sibling that replaces ``path`` when the block ends without error."""
    path = Path(path)
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open: mode {mode!r}, expected 'w' or 'wb'")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise ConfigError(f"cannot write {path}: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise ConfigError(f"cannot write {path}: {e.strerror or e}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """``Path(path).write_text(text)``, atomically (see :func:`atomic_open`)."""
    with atomic_open(path) as f:
        f.write(text)
    return Path(path)


def output_file(path: str | Path, field: str) -> Path:
    """``path`` if a file can be written there (its folder exists or can be made, and is writable; no
    folder is in the way); checked before the work that produces it, nothing is left behind."""
    from locomimic.utils.config import writable_folder

    p = Path(path).expanduser()
    if p.is_dir():
        raise ConfigError(f"{field}={str(path)!r}: is a folder, expected a file path")
    writable_folder(p.parent, field, shown=path)
    return p
