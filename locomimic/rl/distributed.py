"""One training run over several processes launched by ``torchrun``: the process group and the collectives.

``torchrun --nproc_per_node=N`` starts N copies of the command with ``WORLD_SIZE``, ``RANK``,
``LOCAL_RANK``, ``MASTER_ADDR`` and ``MASTER_PORT`` set. Each process steps its own env on its own
device (``cuda:LOCAL_RANK`` over NCCL, or the CPU over gloo) with its own seed (:func:`rank_seed`);
the learners stay identical because every rank starts from rank 0's parameters
(:func:`broadcast_module`) and applies the same averaged gradients (:func:`all_reduce_grads`).

Every helper is a no-op (or the identity) in a single process, so the runners call them unconditionally.
Each collective must be reached by every rank in the same order: the runners call them from the same
code path on every rank, never under a rank-dependent condition.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterable, Iterator

import torch
import torch.distributed as dist
from torch import nn

_LAUNCH_VARS = ("RANK", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")


def launched_world_size() -> int:
    """``WORLD_SIZE`` as set by the launcher (1 when started as a plain process)."""
    return int(os.environ.get("WORLD_SIZE", "1"))


def is_distributed() -> bool:
    return dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1


def world_size() -> int:
    return dist.get_world_size() if is_distributed() else 1


def rank() -> int:
    """Global rank of this process (0 in a single process)."""
    return dist.get_rank() if is_distributed() else 0


def local_rank() -> int:
    """Rank on this node: the index of this process's GPU."""
    return int(os.environ.get("LOCAL_RANK", "0")) if is_distributed() else 0


def is_main_process() -> bool:
    """Rank 0: the one process that prints, logs, checkpoints and exports."""
    return rank() == 0


def rank_seed(seed: int) -> int:
    """A distinct seed per rank (``seed + rank``), so the ranks' envs and exploration differ."""
    return seed + rank()


def rank_device(device: str | torch.device) -> str:
    """The device of this process: ``cuda:LOCAL_RANK`` for ``cuda`` / ``cuda:LOCAL_RANK``, ``cpu`` for ``cpu``."""
    device = str(device)
    if launched_world_size() <= 1:
        return device
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if device == "cpu":
        return device
    if device in ("cuda", f"cuda:{local}"):
        if local >= torch.cuda.device_count():
            raise ValueError(f"LOCAL_RANK={local}, but this node has {torch.cuda.device_count()} CUDA device(s)")
        return f"cuda:{local}"
    raise ValueError(
        f"under torchrun each process uses cuda:LOCAL_RANK; expected 'cuda', 'cpu' or 'cuda:{local}', got {device!r}"
    )


def init(device: str | torch.device) -> str:
    """Join the process group of a ``torchrun`` launch (once) and return this process's device.

    NCCL for CUDA, gloo for the CPU. NVLink multicast (NVLS) stays off unless ``NCCL_NVLS_ENABLE`` is
    already set. Without a launcher (``WORLD_SIZE`` unset or 1) nothing happens and ``device`` is returned.
    """
    device = rank_device(device)
    if launched_world_size() <= 1 or dist.is_initialized():
        return device
    missing = [name for name in _LAUNCH_VARS if name not in os.environ]
    if missing:
        raise ValueError(f"WORLD_SIZE={launched_world_size()} but {missing} are not set: launch with torchrun")
    os.environ.setdefault("NCCL_NVLS_ENABLE", "0")
    if device.startswith("cuda"):
        torch.cuda.set_device(device)
        dist.init_process_group(backend="nccl", device_id=torch.device(device))
    else:
        dist.init_process_group(backend="gloo")
    return device


@contextlib.contextmanager
def process_group(device: str) -> Iterator[str]:
    """:func:`init` for the duration of a block; the group is left (after a barrier) only if this block made it."""
    owner = launched_world_size() > 1 and not dist.is_initialized()
    device = init(device)
    try:
        yield device
    except BaseException:
        if owner:  # no barrier: the other ranks may never reach it; torchrun stops them
            dist.destroy_process_group()
        raise
    if owner:
        dist.barrier()  # rank 0 may still be exporting; keep its store alive until everyone is done
        dist.destroy_process_group()


def all_reduce_grads(params: Iterable[nn.Parameter]) -> None:
    """Average the gradients of ``params`` over all ranks in place, with one flat all-reduce.

    Call between ``backward`` and gradient clipping, so every rank clips and steps the same gradient.
    Parameters without a gradient are skipped; that set must be the same on every rank.
    """
    if not is_distributed():
        return
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    flat = torch.cat([g.reshape(-1) for g in grads])
    dist.all_reduce(flat, op=dist.ReduceOp.SUM)  # ReduceOp.AVG is NCCL-only
    flat /= dist.get_world_size()
    offset = 0
    for g in grads:
        g.copy_(flat[offset : offset + g.numel()].view_as(g))
        offset += g.numel()


@torch.no_grad()
def broadcast_module(module: nn.Module, src: int = 0) -> None:
    """Overwrite every parameter and buffer of ``module`` with rank ``src``'s (target networks and
    normaliser statistics included)."""
    if not is_distributed():
        return
    for tensor in module.state_dict(keep_vars=True).values():
        dist.broadcast(tensor.data, src=src)


def all_gather_cat(x: torch.Tensor) -> torch.Tensor:
    """``x [B, ...]`` from every rank, concatenated in rank order: ``[world_size * B, ...]``.

    For statistics that must be the same on every rank (observation normalisers, running scales):
    computed from the gathered batch, they equal a single process's over all ranks' envs.
    """
    if not is_distributed():
        return x
    parts = [torch.empty_like(x) for _ in range(dist.get_world_size())]
    dist.all_gather(parts, x.contiguous())
    return torch.cat(parts)


def past_deadline(deadline: float | None) -> bool:
    """Whether ``time.monotonic()`` has reached ``deadline`` (``None``: never), agreed by all ranks.

    The runners check it once per iteration; under ``torchrun`` one rank past the deadline stops every
    rank at the same iteration (a one-element all-reduce), so no rank waits on a collective alone.
    """
    if deadline is None:
        return False
    late = time.monotonic() >= deadline
    if not is_distributed():
        return late
    device = torch.device("cuda", torch.cuda.current_device()) if dist.get_backend() == "nccl" else torch.device("cpu")
    flag = torch.tensor([float(late)], device=device)
    dist.all_reduce(flag, op=dist.ReduceOp.MAX)
    return bool(flag.item())
