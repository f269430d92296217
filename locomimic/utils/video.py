"""One video writer for every command that renders (``locomimic-play``, ``locomimic-motion render``,
``locomimic-deploy sim2sim``): frames streamed to a file as they are rendered, never held in memory
(3000 frames of 640 x 480, a one-minute clip, are 2.8 GB).

A video is written beside its path and renamed over it when the writer closes, so it appears whole or
not at all: a rollout stopped by Ctrl-C or an error inside the writer's ``with`` block leaves none, as
an encoding error does. A folder (a path without suffix) receives ``frame_00000.png, ...`` instead.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from locomimic.utils.config import ConfigError, writable_folder

PRESET = "superfast"
"""x264 preset of .mp4 videos: about half the encoding time of the default (medium), files about twice as
large (0.3 MB for 500 Cartpole frames)."""


def check_video_path(path: str | Path, suffixes: tuple[str, ...] = (".mp4",), field: str = "video") -> Path:
    """``path`` if :class:`VideoWriter` can write it: a file with one of ``suffixes``, or a folder (no suffix)
    of PNG frames, in a folder that exists or can be created and that this process can write in (probed,
    nothing is left)."""
    path = Path(path)
    if path.suffix not in ("", *suffixes):
        raise ConfigError(f"{field}={str(path)!r}: expected a file ending in {' or '.join(suffixes)}, or a folder "
                          f"without suffix for PNG frames")  # fmt: skip
    if path.suffix and path.is_dir():
        raise ConfigError(f"{field}={str(path)!r}: is a folder, expected a file ending in {path.suffix}")
    writable_folder(path.parent if path.suffix else path, field, shown=path)
    return path


class VideoWriter:
    """Frames to ``path``, one at a time: an ``.mp4`` (x264 through imageio-ffmpeg, encoding in its own
    process while the rollout goes on), a ``.gif``, or PNG frames in a folder; a context manager."""

    def __init__(self, path: str | Path, fps: float = 50, suffixes: tuple[str, ...] = (".mp4",), field: str = "video"):
        import imageio.v2 as imageio

        self.path = check_video_path(path, suffixes, field)
        self.fps = fps
        self.frames = 0
        self._imageio = imageio
        self._writer = self._tmp = None
        if not self.path.suffix:
            self.path.mkdir(parents=True, exist_ok=True)
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.stem}.", suffix=self.path.suffix)
        os.close(fd)
        self._tmp = Path(tmp)
        args = {"macro_block_size": 1, "ffmpeg_params": ["-preset", PRESET]} if self.path.suffix == ".mp4" else {}
        self._writer = imageio.get_writer(self._tmp, fps=fps, **args)

    def append(self, frame: np.ndarray) -> None:
        try:
            if self._writer is not None:
                self._writer.append_data(frame)
            else:
                self._imageio.imwrite(self.path / f"frame_{self.frames:05d}.png", frame)
        except OSError as e:
            self._discard()
            raise ConfigError(f"cannot write {self.path}: {e.strerror or e}") from None
        self.frames += 1

    def close(self) -> None:
        """Finish the file and move it to :attr:`path` (with no frame, nothing is written)."""
        if self._writer is None:
            return
        if self.frames == 0:  # e.g. stopped before the first frame: no empty file
            self._discard()
            return
        writer, self._writer = self._writer, None
        try:
            writer.close()
            os.chmod(self._tmp, 0o644)  # mkstemp makes it private; a video is for sharing
            os.replace(self._tmp, self.path)
        except OSError as e:
            self._tmp.unlink(missing_ok=True)
            raise ConfigError(f"cannot write {self.path}: {e.strerror or e}") from None

    def _discard(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.close()
            except Exception:  # noqa: BLE001 - the error being reported is the first one
                pass
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:  # interrupted or failed: no half video under its name
            self._discard()
