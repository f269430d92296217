"""Motion data: the clip format, CSV and GMR conversion, LAFAN1 download and the on-device motion library.

Names are imported from their modules at first use (:mod:`locomimic.utils.lazy`): ``locomimic-motion``
answers a bad argument before torch and the simulator are imported.
"""

from __future__ import annotations

from locomimic.utils.lazy import lazy_attributes

_HOMES = {
    "clip_from_qpos": "convert",
    "convert_csv": "convert",
    "qvel_from_qpos": "convert",
    "resample": "convert",
    "DEFAULT_URL": "fetch",
    "MotionFetchError": "fetch",
    "default_cache_dir": "fetch",
    "fetch_lafan1": "fetch",
    "convert_gmr": "gmr",
    "read_gmr": "gmr",
    "MotionClip": "formats",
    "MotionFormatError": "formats",
    "load_csv": "formats",
    "load_npz": "formats",
    "save_npz": "formats",
    "ClipSpec": "dataset",
    "resolve_clips": "dataset",
    "MotionLibrary": "library",
    "MotionState": "library",
}

__all__ = sorted(_HOMES)
__getattr__, __dir__ = lazy_attributes(__name__, _HOMES)
