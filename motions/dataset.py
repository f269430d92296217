"""Motion datasets: the clips a tracking policy trains on, from files, folders, globs or a manifest.

``motion_file`` (of the tracking task's config or its motion command) names the clips in any of these
forms, or a list mixing them:

- an NPZ file (``walk.npz``);
- a folder: every ``*.npz`` below it (sorted by path), weight 1 each;
- a glob (``clips/walk_*.npz``, ``**`` recursive): the matching files, weight 1 each;
- a manifest, YAML (``.yaml`` / ``.yml``) or JSON (``.json``)::

      clips:
        - file: walk.npz          # relative to the manifest's folder
          weight: 2.0             # optional (default 1): relative frequency of starts on the clip
        - file: dance.npz
          frames: [100, 400]      # optional: frames 100 .. 399 of the file

Every clip has a name (:attr:`ClipSpec.name`): its file name, with ``[start:end]`` for a frame range,
or its path below the clips' common folder where file names repeat. Logs, ``locomimic-eval``'s per-clip
table, the ONNX metadata (``motion_clips``) and ``locomimic-deploy sim2sim --motion`` use that name.
A bad manifest fails with one line naming the manifest, the entry and the field.
"""

from __future__ import annotations

import fnmatch
import glob
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from locomimic.deploy.motion_file import MotionFormatError, clip_name

MANIFEST_SUFFIXES = (".yaml", ".yml", ".json")
MANIFEST_KEYS = ("file", "weight", "frames")
_GLOB_CHARS = "*?["


@dataclass(frozen=True)
class ClipSpec:
    """One clip of a dataset: a file, its weight and optionally a frame range ``[start, end)`` of it."""

    path: Path
    weight: float = 1.0
    frames: tuple[int, int] | None = None
    source: str = ""
    """Where the clip was named, for errors (``set.yaml: clips[2]``); the path when given directly."""
    name: str = ""
    """How logs, eval and the metadata name the clip (set by :func:`resolve_clips`)."""


def resolve_clips(motion_file: str | Path | Sequence[str | Path]) -> list[ClipSpec]:
    """The clips that ``motion_file`` names (see the module docstring), in order, with their names.

    Only the files' existence is checked here; :func:`load_clips` reads them and checks the frame ranges.
    """
    items = [motion_file] if isinstance(motion_file, (str, Path)) else list(motion_file)
    if not items:
        raise MotionFormatError("motion_file=[]: expected at least one clip (a file, folder, glob or manifest)")
    specs: list[ClipSpec] = []
    for item in items:
        specs += _resolve_one(str(item))
    if not any(s.weight > 0 for s in specs):
        raise MotionFormatError(f"motion_file={_shown(motion_file)}: every clip has weight 0; expected at least "
                                f"one with a weight > 0")
    seen: dict[tuple[Path, tuple[int, int] | None], str] = {}
    for s in specs:
        key = (s.path.resolve(), s.frames)
        if key in seen:
            raise MotionFormatError(f"{s.source}: {clip_name(s.path.name, s.frames)} is named twice (also by "
                                    f"{seen[key]}); give one entry a larger weight instead")
        seen[key] = s.source
    return _named(specs)


def select_clips(specs: list[ClipSpec], patterns: Sequence[str] | None) -> list[ClipSpec]:
    """The clips whose name matches one of ``patterns`` (shell patterns, ``walk_*``; None: all), in order.

    A selection of clips that all have weight 0 (held out of training, evaluated now) weighs them equally."""
    if patterns is None:
        return specs
    patterns = [str(p) for p in ([patterns] if isinstance(patterns, str) else patterns)]
    names = [s.name for s in specs]
    unmatched = [p for p in patterns if not any(fnmatch.fnmatchcase(n, p) for n in names)]
    if unmatched:
        shown = ", ".join(names[:8]) + (f", ... ({len(names)} clips)" if len(names) > 8 else "")
        raise MotionFormatError(f"clips={unmatched}: no clip of the dataset matches (clips: {shown})")
    chosen = [s for s in specs if any(fnmatch.fnmatchcase(s.name, p) for p in patterns)]
    if not any(s.weight > 0 for s in chosen):
        chosen = [replace(s, weight=1.0) for s in chosen]
    return chosen


def load_clips(specs: Sequence[ClipSpec], load: Callable[[Path], object]) -> list:
    """``load(path)`` of every clip's file (each file read once), cut to the clip's frame range.

    ``load`` returns a :class:`~locomimic.motions.MotionClip` (e.g. :func:`locomimic.motions.load_npz` with
    the command's names); a range outside the file's frames fails naming the manifest entry.
    """
    cache: dict[Path, object] = {}
    out = []
    for s in specs:
        key = s.path.resolve()
        if key not in cache:
            cache[key] = load(s.path)
        clip = cache[key]
        if s.frames is not None:
            start, end = s.frames
            if end > clip.num_frames:
                raise MotionFormatError(f"{s.source}: field frames: [{start}, {end}] is outside {s.path.name}'s "
                                        f"{clip.num_frames} frames (expected 0 <= start < end <= {clip.num_frames})")
            clip = clip.frame_range(start, end)
        out.append(clip)
    return out


# ---------------------------------------------------------------------- the forms of motion_file
def _resolve_one(item: str) -> list[ClipSpec]:
    path = Path(item).expanduser()
    if any(c in item for c in _GLOB_CHARS) and not path.exists():
        matches = sorted(glob.glob(os.path.expanduser(item), recursive=True))
        files = [Path(m) for m in matches if Path(m).is_file()]
        if not files:
            raise MotionFormatError(f"motion_file={item!r}: the pattern matches no file")
        for f in files:
            _check_npz(f, f"motion_file={item!r}: {f}")
        return [ClipSpec(f, source=str(f)) for f in files]
    if path.is_dir():
        files = sorted(path.rglob("*.npz"))
        if not files:
            has_csv = any(path.rglob("*.csv"))
            csv = " (it holds CSV files: convert them first, locomimic-motion convert)" if has_csv else ""
            raise MotionFormatError(f"motion_file={item!r}: the folder holds no .npz clip{csv}")
        return [ClipSpec(f, source=str(f)) for f in files]
    if path.suffix.lower() in MANIFEST_SUFFIXES:
        return _read_manifest(path)
    _check_npz(path, f"motion_file={item!r}")
    return [ClipSpec(path, source=str(path))]


def _check_npz(path: Path, what: str) -> None:
    if path.suffix.lower() == ".csv":
        raise MotionFormatError(f"{what}: the tracking task reads NPZ clips; convert the CSV first "
                                f"(locomimic-motion convert, or locomimic.motions.convert_csv)")
    if not path.is_file():
        raise MotionFormatError(f"{what}: no such file")


def _read_manifest(path: Path) -> list[ClipSpec]:
    if not path.is_file():
        raise MotionFormatError(f"{path}: manifest not found")
    try:
        text = path.read_text(encoding="utf-8")
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except (UnicodeDecodeError, ValueError) as e:  # json.JSONDecodeError is a ValueError
        raise MotionFormatError(f"{path}: not a readable manifest ({str(e).splitlines()[0]})") from None
    except Exception as e:  # yaml.YAMLError: the first line says where
        raise MotionFormatError(f"{path}: not a readable manifest ({str(e).splitlines()[0]})") from None
    if isinstance(data, dict):
        unknown = sorted(set(data) - {"clips"})
        if unknown:
            raise MotionFormatError(f"{path}: unknown key(s) {unknown} (expected 'clips')")
        data = data.get("clips")
    if not isinstance(data, list) or not data:
        raise MotionFormatError(f"{path}: expected 'clips:' with a list of entries (file, weight, frames), "
                                f"found {type(data).__name__}")
    return [_entry(path, i, entry) for i, entry in enumerate(data)]


def _entry(manifest: Path, i: int, entry) -> ClipSpec:
    where = f"{manifest}: clips[{i}]"
    if isinstance(entry, str):
        entry = {"file": entry}
    if not isinstance(entry, dict):
        raise MotionFormatError(f"{where}: expected a mapping with file, weight, frames; found {entry!r}")
    unknown = [k for k in entry if k not in MANIFEST_KEYS]
    if unknown:
        raise MotionFormatError(f"{where}: unknown key {unknown[0]!r} (expected {', '.join(MANIFEST_KEYS)})")
    file = entry.get("file")
    if not isinstance(file, str) or not file:
        raise MotionFormatError(f"{where}: field file: expected the path of an NPZ clip, found {file!r}")
    path = Path(file).expanduser()
    path = path if path.is_absolute() else manifest.parent / path
    _check_npz(path, f"{where}: field file: {file}")
    weight = entry.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not math.isfinite(weight) or weight < 0:
        raise MotionFormatError(f"{where}: field weight: expected a number >= 0, found {weight!r}")
    frames = entry.get("frames")
    if frames is not None:
        ok = (isinstance(frames, (list, tuple)) and len(frames) == 2
              and all(isinstance(f, int) and not isinstance(f, bool) for f in frames))
        if not ok or not 0 <= frames[0] < frames[1]:
            raise MotionFormatError(f"{where}: field frames: expected [start, end] with 0 <= start < end "
                                    f"(frames start .. end - 1 of the file), found {frames!r}")
        frames = (int(frames[0]), int(frames[1]))
    return ClipSpec(path, float(weight), frames, source=where)


def _named(specs: list[ClipSpec]) -> list[ClipSpec]:
    """Each clip named by its file name (plus range), or by its path below the common folder where
    file names repeat."""
    base = [s.path.name for s in specs]
    if len(set(base)) < len({s.path.resolve() for s in specs}):
        resolved = [s.path.resolve() for s in specs]
        root = Path(os.path.commonpath([p.parent for p in resolved]))
        base = [p.relative_to(root).as_posix() for p in resolved]
    return [replace(s, name=clip_name(b, s.frames)) for s, b in zip(specs, base)]


def _shown(motion_file) -> str:
    return repr(str(motion_file)) if isinstance(motion_file, (str, Path)) else repr([str(m) for m in motion_file])
