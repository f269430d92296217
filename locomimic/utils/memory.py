"""How much memory a device has free, and the refusal of a size that does not fit, before it is allocated.

:func:`check_fits` compares an estimate (bytes per world x worlds) with :func:`free_memory` (host RAM on
the CPU, within the process's cgroup limit; ``torch.cuda.mem_get_info`` on CUDA) and raises one
ConfigError line with the estimate and the largest number of worlds that fits:
``env.num_envs=100000000: needs about 15.2 GB (152 kB a world), the cpu has 7.8 GB free; at most 48000 worlds fit``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

from locomimic.utils.config import ConfigError

if TYPE_CHECKING:  # torch is imported when a device is asked about: importing this module stays light
    import torch


def format_bytes(n: float) -> str:
    """``152 kB``, ``15.2 GB`` (powers of 1000, three significant digits)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def _round_down(n: int) -> int:
    """``48213`` -> ``48000``: two significant digits, down (the estimate is no more exact than that)."""
    if n < 100:
        return max(n, 0)
    step = 10 ** (int(math.log10(n)) - 1)
    return n // step * step


def _cgroup_free() -> int | None:
    """Bytes the process's cgroup (a container's memory limit) still allows, if it has a limit."""
    v1 = "/sys/fs/cgroup/memory/memory."
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),  # cgroup v2
                         (v1 + "limit_in_bytes", v1 + "usage_in_bytes")):
        try:
            cap, used = Path(limit).read_text().strip(), Path(usage).read_text().strip()
        except OSError:
            continue
        if cap.isdigit() and int(cap) < 1 << 60:  # v1 writes a huge number for "no limit"
            return max(int(cap) - int(used), 0)
    return None


def _host_free() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` (what can be allocated without swapping), or the free pages."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def free_memory(device: str | torch.device) -> tuple[int, str] | None:
    """``(bytes free, the device's name in a message)``, or None where it cannot be told."""
    import torch

    device = torch.device(device)
    if device.type == "cuda":
        free, _ = torch.cuda.mem_get_info(device)
        # memory torch's caching allocator holds but does not use is free for the next tensors too
        free += torch.cuda.memory_reserved(device) - torch.cuda.memory_allocated(device)
        return free, f"{device.type}:{device.index if device.index is not None else torch.cuda.current_device()}"
    frees = [f for f in (_host_free(), _cgroup_free()) if f is not None]
    return (min(frees), "the cpu") if frees else None


def check_fits(num_envs: int, per_world: int, device: str | torch.device, needs: str = "needs",
               taken_per_world: int = 0, key: str = "env.num_envs") -> None:
    """Refuse ``num_envs`` worlds of ``per_world`` bytes unless they fit in the device's free memory;
    ``needs`` says what needs it (``"PPO's rollout and update need"``).

    ``taken_per_world``: bytes a world already holds (the env, when a runner's storage is checked), given
    back by a smaller run, so they count toward the largest size that fits.
    """
    free = free_memory(device)
    if free is None:
        return
    available, name = free
    need = num_envs * per_world
    if need <= available:
        return
    fit = _round_down(int((available + num_envs * taken_per_world) // (per_world + taken_per_world)))
    at_most = f"at most {fit} worlds fit" if fit >= 1 else "not even one world fits"
    more = " more" if taken_per_world else ""
    raise ConfigError(f"{key}={num_envs}: {needs} about {format_bytes(need)}{more} ({format_bytes(per_world)} a "
                      f"world), {name} has {format_bytes(available)} free; {at_most}")
