"""The Hydra command line: config errors before any work, run folders, resume, export, play."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir

from locomimic.cli.train import train
from locomimic.conf import CONF_DIR
from locomimic.utils.config import ConfigError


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
    with pytest.raises(ConfigError, match="no run of Cartpole/ppo with a model_<iteration>.pt checkpoint"):
        run_train(tmp_path, "resume=true")
    with pytest.raises(ConfigError, match="run_dir='nowhere' is not a folder"):
        run_train(tmp_path, "resume=true", "run_dir=nowhere")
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
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [1, 2] and all("time_s" in r and "loss/value" in r for r in rows)

    again = run_train(tmp_path, "iterations=1", "resume=true", "env.num_envs=8", "agent.num_steps_per_env=8")
    assert again == run
    assert (run / "model_3.pt").is_file()

    (run.parent / "9999-12-31_00-00-00-deadbeef").mkdir()  # newer, but never saved (e.g. killed at once)
    assert run_train(tmp_path, "iterations=1", "resume=true") == run  # the run's own settings, not the defaults
    assert sorted(p.name for p in run.glob("config*.yaml")) == ["config.yaml"]  # nothing changed
    from locomimic.cli.runners import load_run

    env, runner, _ = load_run(run, device="cpu")
    assert env.num_envs == 8 and runner.cfg["num_steps_per_env"] == 8 and runner.current_iteration == 4

    run_train(tmp_path, "iterations=1", "resume=true", "agent.algorithm.learning_rate=3e-4")
    assert yaml.safe_load((run / "config.yaml").read_text())["agent"]["algorithm"]["learning_rate"] == 3e-4
    before = yaml.safe_load((run / "config_until_4.yaml").read_text())  # the settings until then are kept
    assert before["agent"]["algorithm"]["learning_rate"] == 1e-3 and before["env_overrides"]["num_envs"] == 8
    with pytest.raises(ConfigError, match="trained with agent=ppo, not sac"):
        run_train(tmp_path, "iterations=1", "resume=true", f"run_dir={run}", "agent=sac")


def test_interrupted_run_keeps_its_iterations(tmp_path, monkeypatch):
    from locomimic.agents.ppo import PpoRunner as Runner

    learn = Runner.learn

    def interrupted(self, num_iterations, **kw):  # Ctrl-C after two of the iterations
        learn(self, 2, **kw)
        raise KeyboardInterrupt

    monkeypatch.setattr(Runner, "learn", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_train(tmp_path, "iterations=100", "env.num_envs=4", "agent.num_steps_per_env=4")
    run = next((tmp_path / "Cartpole" / "ppo").iterdir())
    assert (run / "model_2.pt").is_file()  # saved on the way out (save_interval is 50)


def test_damaged_checkpoint_is_named_with_the_others(tmp_path):
    run = run_train(tmp_path, "iterations=2", "env.num_envs=4", "agent.num_steps_per_env=4", "agent.save_interval=1",
                    "export_onnx=false")
    (run / "model_2.pt").write_bytes(b"truncated")
    with pytest.raises(ConfigError, match=r"model_2.pt could not be read.*other checkpoints .*\['model_1.pt'\]"):
        run_train(tmp_path, "iterations=1", "resume=true")
    from locomimic.cli.runners import load_run

    _, runner, _ = load_run(run, device="cpu", checkpoint="model_1.pt")  # a file name is looked up in the run
    assert runner.current_iteration == 1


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
    from locomimic.cli.runners import load_run

    env, _, _ = load_run(run, device="cpu", num_envs=2)
    assert "upright" not in env.reward_manager.term_names


@pytest.mark.parametrize("command", ["eval", "export", "play"])
def test_run_dir_is_required(command):
    from locomimic.cli.run_folders import run_dir_arg

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name=command)
    with pytest.raises(ConfigError, match="run_dir=...: required"):
        run_dir_arg(cfg)


def test_video_path_is_checked():
    from locomimic.utils.video import check_video_path

    assert check_video_path("out.mp4").suffix == ".mp4" and check_video_path("frames").suffix == ""
    with pytest.raises(ValueError, match="video='out.gif': expected a file ending in .mp4, or a folder"):
        check_video_path("out.gif")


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
    from locomimic.cli.runners import load_run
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
    from locomimic.cli.run_config import resolve_run_config

    args = ["task=Tracking-Flat-G1", f"agent={agent}", *extra]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    resolved, env_cfg = resolve_run_config(cfg, args, agent)
    assert env_cfg.commands["motion"].sampling_mode == expected
    if agent != "ppo":  # recorded with the run, so eval and play rebuild the same env
        assert resolved["env_overrides"]["commands.motion.sampling_mode"] == expected


def test_tdmpc2_run_evaluates_with_its_policy_prior_on_request(tmp_path):
    small = ["agent.latent_dim=16", "agent.enc_dim=16", "agent.mlp_dim=16", "agent.num_bins=11", "agent.batch_size=8",
             "agent.seed_iterations=1", "agent.num_samples=8", "agent.num_pi_trajs=2", "agent.num_elites=2",
             "agent.explore_envs=1", "agent.horizon=2", "agent.mppi_iterations=1"]
    run = run_train(tmp_path, "agent=tdmpc2", "iterations=2", "env.num_envs=2", "export_onnx=false", *small)
    from locomimic.cli.runners import load_run

    _, runner, _ = load_run(run, device="cpu", num_envs=2, plan=False)
    assert runner.cfg.plan is False and runner.current_iteration == 2
    assert load_run(run, device="cpu", num_envs=2)[1].cfg.plan is True  # as trained
    ppo = run_train(tmp_path, "iterations=1", "env.num_envs=2", "agent.num_steps_per_env=2", "export_onnx=false")
    with pytest.raises(ConfigError, match="only TD-MPC2 runs plan"):
        load_run(ppo, device="cpu", plan=False)
