"""Task registry, entry-point discovery and the tutorial's example package."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

import locomimic
from locomimic import registry

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "my_tasks"


def test_builtin_tasks_are_listed_and_made():
    assert "Cartpole" in locomimic.list_tasks()
    env = locomimic.make("Cartpole", num_envs=3)
    assert env.num_envs == 3


def test_unknown_task_suggests_close_names():
    with pytest.raises(KeyError, match="did you mean"):
        locomimic.make("Cartpol")


def test_make_rejects_unknown_override():
    with pytest.raises(AttributeError, match="no field 'episode_len'"):
        locomimic.make("Cartpole", num_envs=2, episode_len=3.0)


def test_entry_point_discovery_of_the_tutorial_package(tmp_path, monkeypatch):
    """A separately installed package registers its task through the ``locomimic.tasks`` group."""
    dist = tmp_path / "my_tasks-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-tasks\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text("[locomimic.tasks]\nmy_tasks = my_tasks\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.syspath_prepend(str(EXAMPLE))
    monkeypatch.setattr(registry, "_discovered", False)
    sys.modules.pop("my_tasks", None)
    assert "Pendulum-Hold" in locomimic.list_tasks()
    env = locomimic.make("Pendulum-Hold", num_envs=2)
    obs, _ = env.reset()
    obs, reward, *_ = env.step(torch.zeros(2, 1))
    assert obs["policy"].shape == (2, 2) and reward.shape == (2,)


def test_broken_plugin_warns_and_keeps_other_tasks(tmp_path, monkeypatch):
    dist = tmp_path / "broken-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[locomimic.tasks]\nbroken = no_such_module_xyz\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_discovered", False)
    with pytest.warns(UserWarning, match="no_such_module_xyz"):
        names = locomimic.list_tasks()
    assert "Cartpole" in names
