"""Task registry, entry-point discovery and the tutorial's example package."""

from __future__ import annotations

import os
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
    monkeypatch.setattr(registry, "_discovered", set())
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
    monkeypatch.setattr(registry, "_discovered", set())
    with pytest.warns(UserWarning, match="no_such_module_xyz"):
        names = locomimic.list_tasks()
    assert "Cartpole" in names


def test_builtin_agents_and_pipelines_are_registered():
    assert {"ppo", "sac", "meansac", "tdmpc2"} <= set(locomimic.list_agents())
    assert "passive_walker" in locomimic.list_pipelines()
    with pytest.raises(KeyError, match=r"unknown agent 'mensac'; did you mean \['meansac'"):
        locomimic.get_agent("mensac")


def test_agent_config_is_the_defaults_under_the_task_s_overrides():
    from locomimic.agents.ppo import ppo_config
    from locomimic.tasks.cartpole.cartpole_env_cfg import cartpole_ppo_cfg

    defaults = locomimic.get_agent("ppo").config()
    assert defaults == ppo_config() and defaults["num_steps_per_env"] == 24
    assert locomimic.agent_config("ppo")["num_steps_per_env"] == 24
    tuned = locomimic.agent_config("ppo", "Cartpole")
    assert tuned["num_steps_per_env"] == cartpole_ppo_cfg()["num_steps_per_env"] == 32
    assert tuned["algorithm"]["class_name"] == "PPO"  # keys the task leaves alone keep the defaults
    assert locomimic.agent_config("sac", "Cartpole") == locomimic.get_agent("sac").config()  # no SAC overrides
    defaults["num_steps_per_env"] = 1  # a copy: the registered defaults stay as they were
    assert locomimic.get_agent("ppo").config()["num_steps_per_env"] == 24


TOY_AGENT = '''
"""A third-party agent: a linear Gaussian policy trained by REINFORCE on each step's reward (one-step
returns), written against locomimic's public API only."""

import torch
from torch import nn

from locomimic import register_agent
from locomimic.export import export_policy
from locomimic.rl import EpisodeStats, MetricLogger, load_checkpoint, save_checkpoint, training_iterations

DEFAULTS = {"num_steps": 4, "learning_rate": 0.01, "noise_std": 0.5, "save_interval": 2}


class ToyRunner:
    def __init__(self, env, cfg, log_dir=None, device="cpu", logger_backend="none", project="locomimic"):
        unknown = sorted(set(cfg) - set(DEFAULTS))
        if unknown:
            raise TypeError(f"ToyRunner() got an unexpected keyword argument {unknown[0]!r}")
        self.env, self.cfg = env, {**DEFAULTS, **cfg}
        self.log_dir = log_dir
        self.policy = nn.Linear(env.observation_dims["policy"], env.num_actions)
        self.optimizer = torch.optim.Adam(self.policy.parameters(), lr=self.cfg["learning_rate"])
        self.stats = EpisodeStats(env.num_envs, env.device)
        self.metrics = MetricLogger(log_dir, backend=logger_backend, project=project)
        self.obs, _ = env.reset()
        self.current_iteration = 0
        self._batch = []

    def collect(self):
        for _ in range(self.cfg["num_steps"]):
            obs = self.obs["policy"]
            with torch.no_grad():
                action = self.policy(obs) + self.cfg["noise_std"] * torch.randn(obs.shape[0], self.env.num_actions)
            self.obs, reward, terminated, truncated, _ = self.env.step(action.clamp(-1, 1))
            self.stats.update(reward, terminated | truncated)
            self._batch.append((obs, action, reward))

    def update(self):
        obs, action, reward = (torch.cat(x) for x in zip(*self._batch))
        self._batch.clear()
        log_prob = -((action - self.policy(obs)) ** 2).sum(-1) / (2 * self.cfg["noise_std"] ** 2)
        loss = -((reward - reward.mean()) * log_prob).mean()
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        return {"loss": float(loss)}

    def learn(self, num_iterations, deadline=None):
        for step in training_iterations(self, num_iterations, deadline, 1, self.cfg["save_interval"]):
            self.collect()
            losses = self.update()
            self.metrics.log({**self.stats.pop(), **losses}, step.index + 1)

    def act(self, obs, deterministic=True):
        with torch.no_grad():
            return self.policy(obs["policy"])

    def save(self, path):
        save_checkpoint({"policy": self.policy.state_dict(), "iter": self.current_iteration,
                         "elapsed_s": self.metrics.elapsed_s}, path)

    def load(self, path):
        state = load_checkpoint(path, required=("policy", "iter"), kind="toy agent")
        self.policy.load_state_dict(state["policy"])
        self.current_iteration = state["iter"]
        self.metrics.resume(self.current_iteration, state["elapsed_s"])

    def export_onnx(self, path, metadata=None):
        return export_policy(self.policy, self.policy.in_features, path, env=self.env, metadata=metadata,
                             probe=self.obs["policy"])


register_agent("toy", ToyRunner, DEFAULTS, description="REINFORCE on a linear policy (tests/test_registry.py)")
'''


def _toy_agent_package(root: Path) -> Path:
    """``toy_agents``, a package apart from locomimic that registers the ``toy`` agent through the
    ``locomimic.agents`` entry-point group, as ``pip install`` would leave it."""
    (root / "toy_agents").mkdir(parents=True)
    (root / "toy_agents" / "__init__.py").write_text(TOY_AGENT)
    dist = root / "toy_agents-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-agents\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text("[locomimic.agents]\ntoy_agents = toy_agents\n")
    return root


def test_a_third_party_agent_trains_through_locomimic_train(tmp_path, monkeypatch):
    """``locomimic-train agent=toy`` finds an installed package's agent through the registry, with its
    defaults as Hydra's ``agent=toy`` entry; eval / play / export rebuild its runner the same way."""
    import subprocess

    import yaml

    package = _toy_agent_package(tmp_path / "site")
    runs = tmp_path / "runs"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(package), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.train", "task=Cartpole", "agent=toy", "agent.learning_rate=0.05",
         "iterations=3", "env.num_envs=4", "device=cpu", "logger=none", f"runs_root={runs}"],
        capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "agent toy" in out.stdout
    (run,) = (runs / "Cartpole" / "toy").iterdir()
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["agent_choice"] == "toy"
    assert resolved["agent"] == {"num_steps": 4, "learning_rate": 0.05, "noise_std": 0.5, "save_interval": 2}
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_2.pt", "model_3.pt"]
    assert (run / "policy.onnx").is_file() and len((run / "metrics.jsonl").read_text().splitlines()) == 3

    from locomimic.cli.runners import load_run

    monkeypatch.syspath_prepend(str(package))
    monkeypatch.setattr(registry, "_AGENTS", dict(registry._AGENTS))  # the toy agent leaves with the test
    monkeypatch.setattr(registry, "_discovered", set())
    monkeypatch.delitem(sys.modules, "toy_agents", raising=False)
    env, runner, _ = load_run(run, device="cpu", num_envs=2)
    assert type(runner).__name__ == "ToyRunner" and runner.current_iteration == 3
    saved = torch.load(run / "model_3.pt", weights_only=False)["policy"]
    torch.testing.assert_close(runner.policy.state_dict(), saved)
    assert runner.act(env.reset()[0]).shape == (2, env.num_actions)
