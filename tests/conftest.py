"""Shared fixtures: CPU by default, CUDA for tests marked ``gpu`` when a device is present."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "offline")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


def pytest_collection_modifyitems(config, items):
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA device")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def device() -> str:
    return "cpu"


@pytest.fixture
def gpu_device() -> str:
    return "cuda"


@pytest.fixture
def shared_dir() -> Path:
    return SHARED


@pytest.fixture
def single_thread():
    """Tiny CPU models: torch's intra-op threads only add overhead and stall when processes share the cores."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def no_env(monkeypatch):
    """Building an env fails the test: each refused value must be caught before one exists."""
    from locomimic.envs import ManagerBasedRlEnv

    def built(*args, **kwargs):
        raise AssertionError("an env was built before the bad value was refused")

    monkeypatch.setattr(ManagerBasedRlEnv, "__init__", built)
