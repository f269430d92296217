"""Index sets of the env step: consecutive ids as a ``slice`` (a free view), others as a long tensor read with
``index_select``.

On the CPU (torch 2.13) advanced indexing ``x[:, ids]`` costs 2-3x ``x.index_select(1, ids)`` and ``x[:, [list]]``
about 15x (the list becomes a tensor, on CUDA a host-to-device copy, at every call); the results are equal
bitwise (``benchmarks/index_patterns.py``).
"""

from __future__ import annotations

import torch


def as_index(ids: list[int], device) -> slice | torch.Tensor:
    """Consecutive ids as a ``slice`` (indexing with it is a free view, not a gather kernel), others
    as a long tensor on ``device``."""
    if ids and ids == list(range(ids[0], ids[0] + len(ids))):
        return slice(ids[0], ids[0] + len(ids))
    return torch.tensor(ids, dtype=torch.long, device=device)


def take(x: torch.Tensor, index: slice | torch.Tensor, dim: int = 1) -> torch.Tensor:
    """``x`` at ``index`` along ``dim``: a view for a slice, ``index_select`` for a long tensor."""
    if isinstance(index, slice):
        return x[(slice(None),) * dim + (index,)]
    return x.index_select(dim, index)
