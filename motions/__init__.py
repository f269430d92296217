"""Motion data: the clip format, CSV conversion, LAFAN1 download and the on-device motion library."""

from locomimic.motions.convert import angular_velocity, clip_from_qpos, convert_csv, finite_difference, resample
from locomimic.motions.fetch import DEFAULT_URL, MotionFetchError, default_cache_dir, fetch_lafan1
from locomimic.motions.formats import MotionClip, MotionFormatError, load_csv, load_npz, save_npz
from locomimic.motions.library import MotionLibrary, MotionState

__all__ = [
    "DEFAULT_URL",
    "MotionClip",
    "MotionFetchError",
    "MotionFormatError",
    "MotionLibrary",
    "MotionState",
    "angular_velocity",
    "clip_from_qpos",
    "convert_csv",
    "default_cache_dir",
    "fetch_lafan1",
    "finite_difference",
    "load_csv",
    "load_npz",
    "resample",
    "save_npz",
]
