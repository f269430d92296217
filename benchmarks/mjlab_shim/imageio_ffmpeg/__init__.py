"""Stand-in for imageio-ffmpeg on the GPU machine, where mjlab is imported only to be benchmarked.

mjlab's ``__init__`` asks imageio-ffmpeg for its bundled ffmpeg (68 MB) to configure video writing,
which the benchmark never does; this answers with the system's ffmpeg, if any.
"""

import shutil


def get_ffmpeg_exe() -> str:
    return shutil.which("ffmpeg") or "ffmpeg"
