"""The ``torch_threads`` setting reaches torch (and OpenMP through ``OMP_NUM_THREADS``) in every command."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import torch

from locomimic.utils.config import ConfigError
from locomimic.utils.threads import DEFAULT, resolve_threads, set_torch_threads
from tests.test_cli import run_train


@pytest.fixture
def keep_threads():
    n, omp = torch.get_num_threads(), os.environ.get("OMP_NUM_THREADS")
    yield
    torch.set_num_threads(n)
    if omp is None:
        os.environ.pop("OMP_NUM_THREADS", None)
    else:
        os.environ["OMP_NUM_THREADS"] = omp


def test_values(keep_threads):
    assert resolve_threads("auto") == DEFAULT == 1
    assert resolve_threads("all") == len(os.sched_getaffinity(0))
    assert set_torch_threads(2) == 2 and torch.get_num_threads() == 2 and os.environ["OMP_NUM_THREADS"] == "2"
    for bad in (0, -1, 1.5, "many", True):
        with pytest.raises(ConfigError, match="torch_threads=.*expected auto, all or a positive number"):
            resolve_threads(bad)


def test_train_sets_the_threads(tmp_path, keep_threads):
    torch.set_num_threads(1)
    run_train(tmp_path, "iterations=1", "env.num_envs=2", "agent.num_steps_per_env=2", "torch_threads=2")
    assert torch.get_num_threads() == 2
    with pytest.raises(ConfigError, match="torch_threads=0"):
        run_train(tmp_path, "iterations=1", "torch_threads=0")


def test_a_fresh_process_starts_its_pool_at_the_setting(tmp_path):
    """Before torch is imported: the pool of a new process has the setting's size, not the core count."""
    code = ("import sys; from locomimic.utils.threads import set_torch_threads; set_torch_threads(1); "
            "assert 'torch' not in sys.modules; import torch; print(torch.get_num_threads())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1"
