"""The Hydra command line: config errors before any work, run folders, resume, export, play."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir

from locomimic.cli.common import ConfigError
from locomimic.cli.train import train
from locomimic.conf import CONF_DIR


def run_train(tmp_path: Path, *overrides: str, logger: str = "none") -> Path:
    args = [f"runs_root={tmp_path}", "device=cpu", f"logger={logger}", *overrides]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    agent = next((o.split("=")[1] for o in args if o.startswith("agent=")), "ppo")
    return train(cfg, args, agent)


def test_wrong_top_level_key_fails_before_work(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.train", "itertions=3", f"runs_root={tmp_path}"],
        capture_output=True, text=True, timeout=120,
    )
    assert out.returncode != 0
    assert "itertions" in out.stderr
    assert not any(tmp_path.iterdir())


def test_wrong_env_key_names_it(tmp_path):
    with pytest.raises(ConfigError, match="no key 'nope'"):
        run_train(tmp_path, "+env.rewards.nope.weight=1.0")
    with pytest.raises(ConfigError, match="expected a positive integer"):
        run_train(tmp_path, "env.num_envs=-3")
    with pytest.raises(ConfigError, match="unknown task"):
        run_train(tmp_path, "task=NoSuchTask")
    with pytest.raises(ConfigError, match="expected a number"):
        run_train(tmp_path, "+env.episode_length_s=long")
    with pytest.raises(ConfigError, match="capture_step.*expected true or false"):
        run_train(tmp_path, "+env.capture_step=maybe")


def test_train_writes_run_folder_and_resume_continues(tmp_path):
    run = run_train(tmp_path, "iterations=2", "env.num_envs=8", "agent.num_steps_per_env=8",
                    "+env.rewards.alive.weight=0.5", "agent.save_interval=1")
    assert run.parent == tmp_path / "Cartpole" / "ppo"
    stamp, digest = run.name.rsplit("-", 1)
    assert len(digest) == 8
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["agent"]["num_steps_per_env"] == 8  # the command line beats the task default (32)
    assert resolved["env_overrides"]["rewards.alive.weight"] == 0.5
    env_cfg = yaml.safe_load((run / "env_config.yaml").read_text())
    assert env_cfg["rewards"]["alive"]["weight"] == 0.5
    assert (run / "model_2.pt").is_file() and (run / "policy.onnx").is_file()

    again = run_train(tmp_path, "iterations=1", "resume=true", "env.num_envs=8", "agent.num_steps_per_env=8")
    assert again == run
    assert (run / "model_3.pt").is_file()

    (run.parent / "9999-12-31_00-00-00-deadbeef").mkdir()  # newer, but never saved (e.g. killed at once)
    assert run_train(tmp_path, "iterations=1", "resume=true", "env.num_envs=8", "agent.num_steps_per_env=8") == run


def test_bad_term_and_agent_values_fail_without_a_run_folder(tmp_path):
    with pytest.raises(ConfigError, match="'rewards.upright' is a RewardTermCfg: set one of its fields"):
        run_train(tmp_path, "+env.rewards.upright=1")
    with pytest.raises(ConfigError, match="unexpected keyword argument 'learning_rat'"):
        run_train(tmp_path, "+agent.algorithm.learning_rat=3e-4", "env.num_envs=4")
    with pytest.raises(ConfigError, match="motion_file='missing.npz': no such file"):
        run_train(tmp_path, "task=Tracking-Flat-G1", "env.num_envs=2", "+env.motion_file=missing.npz")
    assert not any(tmp_path.rglob("config.yaml"))  # nothing was trained: no run folder is left


def test_term_set_to_null_is_removed_and_recorded(tmp_path):
    run = run_train(tmp_path, "iterations=1", "env.num_envs=4", "agent.num_steps_per_env=4", "export_onnx=false",
                    "+env.rewards.upright=null")
    assert yaml.safe_load((run / "env_config.yaml").read_text())["rewards"]["upright"] is None
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["env_overrides"]["rewards.upright"] is None  # eval and play rebuild the same env
    assert "episode_length_s" not in resolved["env_overrides"]  # train.yaml's null: the task's own value
    from locomimic.cli.common import load_run

    env, _, _ = load_run(run, device="cpu", num_envs=2)
    assert "upright" not in env.reward_manager.term_names


@pytest.mark.parametrize("command", ["eval", "export", "play"])
def test_run_dir_is_required(command):
    from locomimic.cli.common import run_dir_arg

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name=command)
    with pytest.raises(ConfigError, match="run_dir=...: required"):
        run_dir_arg(cfg)


def test_video_path_is_checked():
    from locomimic.envs.render import EnvRenderer

    assert EnvRenderer.check_path("out.mp4").suffix == ".mp4" and EnvRenderer.check_path("frames").suffix == ""
    with pytest.raises(ValueError, match="video='out.gif': expected an .mp4 file"):
        EnvRenderer.check_path("out.gif")


def test_time_limit_stops_training_early_with_checkpoint_and_export(tmp_path, capsys):
    run = run_train(tmp_path, "iterations=500", "time_limit_min=0.0001", "env.num_envs=4", "agent.num_steps_per_env=4")
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_1.pt"]
    assert "time limit of 0.0001 min reached at iteration 1" in capsys.readouterr().out
    assert (run / "policy.onnx").is_file()
    with pytest.raises(ConfigError, match="time_limit_min"):
        run_train(tmp_path / "bad", "iterations=1", "time_limit_min=0")
    with pytest.raises(ConfigError, match="time_limit_min"):
        run_train(tmp_path / "bad", "iterations=1", "time_limit_min=soon")
    with pytest.raises(ConfigError, match="time_limit_min"):
        run_train(tmp_path / "bad", "iterations=1", "time_limit_min=true")
    assert not (tmp_path / "bad").exists()  # refused before any run folder or env exists


def test_sac_and_meansac_runs_live_apart(tmp_path):
    small = ["iterations=1", "env.num_envs=4", "agent.batch_size=8", "agent.actor_hidden_dims=[8]",
             "agent.critic_hidden_dims=[8]", "export_onnx=false"]
    sac = run_train(tmp_path, "agent=sac", *small)
    mean = run_train(tmp_path, "agent=meansac", *small)
    assert sac.parent == tmp_path / "Cartpole" / "sac" and mean.parent == tmp_path / "Cartpole" / "meansac"
    again = run_train(tmp_path, "agent=meansac", "resume=true", *small)
    assert again == mean


def test_export_and_play_commands(tmp_path):
    run = run_train(tmp_path, "iterations=1", "env.num_envs=4", "agent.num_steps_per_env=4", "export_onnx=false")
    out = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.export", f"run_dir={run}", f"output={tmp_path}/p.onnx"],
        capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "p.onnx").is_file()
    from locomimic.cli.common import load_run
    from locomimic.cli.play import rollout

    env, runner, _ = load_run(run, device="cpu", num_envs=2)
    stats = rollout(env, runner, steps=20)
    assert "episode/count" in stats

    from locomimic.utils.gl import gl_backend

    try:
        gl_backend()
    except RuntimeError as e:
        pytest.skip(str(e))
    # a user's shell: MUJOCO_GL unset, so the play command must pick a headless backend itself
    env_vars = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.play", f"run_dir={run}", "steps=5", "num_envs=1",
         f"video={tmp_path}/play.mp4", "device=cpu"],
        capture_output=True, text=True, timeout=300, env=env_vars,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert (tmp_path / "play.mp4").stat().st_size > 0


def test_export_of_missing_run_fails_cleanly(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.export", f"run_dir={tmp_path}/nothing"],
        capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 2 and "no config.yaml" in out.stderr


def test_wandb_offline_logging_needs_no_network(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    run = run_train(tmp_path, "iterations=1", "env.num_envs=4", "agent.num_steps_per_env=4", "export_onnx=false",
                    logger="wandb")
    offline = list(run.rglob("offline-run-*"))
    assert offline, f"no offline wandb run under {run}"


@pytest.mark.parametrize(("agent", "extra", "expected"), [
    ("ppo", [], "adaptive"),
    ("sac", [], "uniform"),  # the task's env default for the off-policy agents
    ("meansac", [], "uniform"),
    ("tdmpc2", [], "uniform"),
    ("sac", ["+env.commands.motion.sampling_mode=adaptive"], "adaptive"),  # the command line wins
])
def test_task_env_defaults_per_agent(agent, extra, expected):
    from locomimic.cli.common import resolve_run_config

    args = ["task=Tracking-Flat-G1", f"agent={agent}", *extra]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    resolved, env_cfg = resolve_run_config(cfg, args, agent)
    assert env_cfg.commands["motion"].sampling_mode == expected
    if agent != "ppo":  # recorded with the run, so eval and play rebuild the same env
        assert resolved["env_overrides"]["commands.motion.sampling_mode"] == expected
