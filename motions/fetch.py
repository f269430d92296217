"""Download public retargeted LAFAN1 G1 clips into a local cache and convert them to NPZ.

The clips are the Hugging Face dataset ``lvhaidong/LAFAN1_Retargeting_Dataset`` (``g1/<name>.csv``,
30 fps). LAFAN1 is CC BY-NC-ND: the project fetches clips on demand and never ships them.
"""

from __future__ import annotations

import os
import re
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

from locomimic.motions.formats import MotionFormatError, load_csv

DEFAULT_URL = "https://huggingface.co/datasets/lvhaidong/LAFAN1_Retargeting_Dataset/resolve/main"
URL_ENV = "LOCOMIMIC_LAFAN1_URL"
CACHE_ENV = "LOCOMIMIC_CACHE"
LAFAN1_FPS = 30.0
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class MotionFetchError(RuntimeError):
    """A clip could not be downloaded; the message names the URL."""


def default_cache_dir() -> Path:
    """``$LOCOMIMIC_CACHE/lafan1``, else ``~/.cache/locomimic/lafan1``."""
    root = os.environ.get(CACHE_ENV)
    return (Path(root).expanduser() if root else Path.home() / ".cache" / "locomimic") / "lafan1"


def fetch_lafan1(name: str, cache_dir: str | Path | None = None, base_url: str | None = None,
                 output_fps: float = 50.0, timeout_s: float = 60.0) -> Path:
    """Path of the NPZ of LAFAN1 clip ``name`` (e.g. ``"dance1_subject2"``), downloading and
    converting it on first use.

    ``base_url`` defaults to ``$LOCOMIMIC_LAFAN1_URL``, else :data:`DEFAULT_URL`; the CSV is read from
    ``<base_url>/g1/<name>.csv``. The CSV and the NPZ land in ``cache_dir`` (default
    :func:`default_cache_dir`), each written to a temporary file and renamed, so an interrupted
    download never leaves a partial file that a later call would trust.
    """
    if not _NAME.match(name):
        raise MotionFetchError(f"fetch_lafan1: expected a clip name like 'dance1_subject2', found {name!r}")
    cache = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    csv_path = cache / f"{name}.csv"
    npz_path = cache / f"{name}_{output_fps:g}fps.npz"
    if npz_path.is_file():
        return npz_path
    if not csv_path.is_file():
        url = f"{(base_url or os.environ.get(URL_ENV) or DEFAULT_URL).rstrip('/')}/g1/{name}.csv"
        _download_csv(url, csv_path, timeout_s)
    from locomimic.motions.convert import convert_csv  # torch: only once a clip is there to convert

    convert_csv(csv_path, npz_path, input_fps=LAFAN1_FPS, output_fps=output_fps)
    return npz_path


def _download_csv(url: str, path: Path, timeout_s: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        os.fchmod(fd, 0o644)  # mkstemp makes it private; the cache is data to share
        with os.fdopen(fd, "wb") as f:
            try:
                with urllib.request.urlopen(url, timeout=timeout_s) as response:
                    while chunk := response.read(1 << 20):
                        f.write(chunk)
            except urllib.error.HTTPError as e:
                raise MotionFetchError(f"could not download {url}: HTTP {e.code} {e.reason}") from e
            except (urllib.error.URLError, OSError) as e:
                raise MotionFetchError(f"could not download {url}: {getattr(e, 'reason', e)}") from e
        try:
            load_csv(tmp)
        except MotionFormatError as e:
            raise MotionFormatError(f"downloaded {url} is not a retargeted G1 CSV: {e}") from e
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
