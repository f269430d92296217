"""Every bad value of a command line stops before any work: one line naming the field and what it accepts,
exit status 2, no env built and no run folder left; and faults during a run (a NaN world) stay counted."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from locomimic.cli.runners import load_run
from locomimic.cli.train import train
from locomimic.conf import CONF_DIR
from locomimic.envs import ManagerBasedRlEnv
from locomimic.utils.config import ConfigError


def run_train(runs_root: Path, *overrides: str) -> Path:
    given = {o.split("=")[0] for o in overrides}
    args = [d for d in (f"runs_root={runs_root}", "device=cpu", "logger=none") if d.split("=")[0] not in given]
    args += overrides
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    agent = next((o.split("=")[1] for o in args if o.startswith("agent=")), "ppo")
    return train(cfg, args, agent)


def run_command(module, argv: list[str], monkeypatch) -> int:
    """A Hydra command's ``main()`` in this process, as its console script runs it; returns the exit status."""
    monkeypatch.setattr(sys, "argv", [module.__name__, *argv])
    with pytest.raises(SystemExit) as e:
        module.main()
    return e.value.code


@pytest.mark.parametrize(("overrides", "message"), [
    (["iterations=0"], r"^iterations=0: expected a positive integer$"),
    (["iterations=-5"], r"^iterations=-5: expected a positive integer$"),
    (["iterations=many"], r"^iterations='many': expected a positive integer$"),
    (["env.episode_length_s=0"], r"^env\.episode_length_s=0: expected a positive number of seconds, at least one env "
                                 r"step \(0\.02 s\)$"),
    (["env.episode_length_s=-2.5"], r"^env\.episode_length_s=-2\.5: expected a positive number of seconds"),
    (["seed=abc"], r"^seed='abc': expected an integer >= 0$"),
    (["seed=1.5"], r"^seed=1\.5: expected an integer >= 0$"),
    (["device=tpu"], r"^device='tpu': expected auto, cpu, cuda or cuda:<index>$"),
])
def test_bad_values_stop_before_any_work(tmp_path, no_env, overrides, message):
    with pytest.raises(ConfigError, match=message):
        run_train(tmp_path / "runs", *overrides)
    assert not (tmp_path / "runs").exists()


def test_unusable_runs_root_is_refused_before_any_work(tmp_path, no_env):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("not a folder")
    with pytest.raises(ConfigError, match=rf"^runs_root='{a_file}': '{a_file}' is a file, expected a folder$"):
        run_train(a_file, "iterations=1")
    under_a_file = rf"^runs_root='{a_file}/runs': cannot create a folder under '{a_file}', a file$"
    with pytest.raises(ConfigError, match=under_a_file):
        run_train(a_file / "runs", "iterations=1")
    if os.geteuid() != 0:  # root writes anywhere: the permission case needs an ordinary user
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o555)
        with pytest.raises(ConfigError, match=rf"^runs_root='{locked}/runs': cannot write in '{locked}'"):
            run_train(locked / "runs", "iterations=1")
    assert not list(tmp_path.rglob("runs"))


def test_a_bad_command_line_exits_2_with_one_line(tmp_path, monkeypatch, capsys):
    from locomimic.cli import train as train_cli

    runs = tmp_path / "runs"
    assert run_command(train_cli, ["iterations=0", f"runs_root={runs}", "device=cpu"], monkeypatch) == 2
    err = capsys.readouterr().err
    assert err == "locomimic-train: error: iterations=0: expected a positive integer\n"
    # Hydra's own refusal (a key train.yaml does not have) exits with the same status
    assert run_command(train_cli, ["itertions=3", f"runs_root={runs}"], monkeypatch) == 2
    assert "Could not override 'itertions'" in capsys.readouterr().err
    assert run_command(train_cli, ["agent=nosuchagent", f"runs_root={runs}"], monkeypatch) == 2
    assert "nosuchagent" in capsys.readouterr().err
    assert not runs.exists()


def test_play_checks_the_video_path_before_the_rollout(tmp_path, monkeypatch, capsys):
    from locomimic.cli import play, runners

    def rollout_started(*args, **kwargs):
        raise AssertionError("the env was built and rolled out before the video path was checked")

    monkeypatch.setattr(runners, "load_run", rollout_started)
    a_file = tmp_path / "taken"
    a_file.write_text("")
    video = a_file / "play.mp4"
    assert run_command(play, [f"run_dir={tmp_path}", f"video={video}", "device=cpu"], monkeypatch) == 2
    err = capsys.readouterr().err
    assert err == f"locomimic-play: error: video='{video}': '{a_file}' is a file, expected a folder\n"
    deeper = a_file / "videos" / "play.mp4"
    assert run_command(play, [f"run_dir={tmp_path}", f"video={deeper}"], monkeypatch) == 2
    assert capsys.readouterr().err == (f"locomimic-play: error: video='{deeper}': cannot create a folder under "
                                       f"'{a_file}', a file\n")
    (tmp_path / "clip.mp4").mkdir()
    assert run_command(play, [f"run_dir={tmp_path}", f"video={tmp_path}/clip.mp4"], monkeypatch) == 2
    assert "is a folder, expected a file ending in .mp4" in capsys.readouterr().err
    assert run_command(play, [f"run_dir={tmp_path}", "seed=abc"], monkeypatch) == 2
    assert capsys.readouterr().err == "locomimic-play: error: seed='abc': expected an integer >= 0\n"


def test_a_foreign_torch_file_says_what_it_lacks(tmp_path):
    run = run_train(tmp_path, "iterations=1", "env.num_envs=4", "agent.num_steps_per_env=4", "export_onnx=false")
    torch.save({"state_dict": {"w": torch.zeros(2)}, "epoch": 3}, run / "model_9.pt")  # another project's file
    expected = (rf"model_9\.pt is not a locomimic PPO checkpoint: it lacks actor_state_dict, critic_state_dict, iter "
                rf"\(its keys: state_dict, epoch\)")
    with pytest.raises(ConfigError, match=expected):
        run_train(tmp_path, "iterations=1", "resume=true", f"run_dir={run}", "agent.algorithm.learning_rate=1e-4")
    assert sorted(p.name for p in run.glob("config*.yaml")) == ["config.yaml"]  # the run's settings untouched
    with pytest.raises(ConfigError, match=expected):
        load_run(run, device="cpu", num_envs=2)  # what eval, export and play call
    torch.save(torch.zeros(3), run / "tensor.pt")
    with pytest.raises(ConfigError, match=r"tensor\.pt is not a locomimic PPO checkpoint: it holds a Tensor, "
                                          r"expected a dict with actor_state_dict, critic_state_dict, iter"):
        load_run(run, device="cpu", num_envs=2, checkpoint="tensor.pt")


def test_a_motion_file_that_fails_the_kinematic_check_leaves_no_run(tmp_path):
    from locomimic.motions import load_npz
    from locomimic.motions.synth import default_walk_clip_path

    clip = load_npz(default_walk_clip_path())
    names = np.array(clip.joint_names)
    names[[0, 3]] = names[[3, 0]]  # the names swapped, not the columns
    arrays = {k: getattr(clip, k)[:50] for k in ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w",
                                                  "body_lin_vel_w", "body_ang_vel_w")}
    np.savez(tmp_path / "swapped.npz", fps=np.array([clip.fps]), joint_names=names,
             body_names=np.array(clip.body_names), **arrays)
    with pytest.raises(ConfigError, match=r"swapped\.npz: forward kinematics .*: body '\w+' is \d\.\d+ m from where"):
        run_train(tmp_path / "runs", "task=Tracking-Flat-G1", "env.num_envs=2",
                  f"+env.motion_file={tmp_path}/swapped.npz")
    assert not (tmp_path / "runs").exists()


def test_nan_world_keeps_the_episode_sums_finite_and_is_counted(tmp_path, monkeypatch, capsys):
    from locomimic.rl import EpisodeStats
    from locomimic.tasks.cartpole.cartpole_env_cfg import CartpoleEnvCfg

    cfg = CartpoleEnvCfg()
    cfg.scene.num_envs = 4
    env = ManagerBasedRlEnv(cfg, device="cpu")
    env.reset()
    stats = EpisodeStats(env.num_envs, env.device, env.nan_resets)
    env.step(torch.zeros(4, 1))
    env.sim.data.qvel[2, :] = float("nan")
    _, reward, terminated, _, extras = env.step(torch.zeros(4, 1))
    stats.update(reward, terminated)
    assert bool(terminated[2]) and torch.isfinite(reward).all() and float(reward[2]) == 0.0
    sums = {k: float(v) for k, v in extras["log"].items() if k.startswith("Episode_Reward/")}
    assert sums and all(np.isfinite(v) for v in sums.values()), sums  # the NaN world's episode was logged
    assert torch.isfinite(env.reward_manager._sums).all()
    assert stats.pop()["sim/nan_resets"] == 1.0 and stats.pop()["sim/nan_resets"] == 0.0  # per call

    # a training run: metrics.jsonl and the console line say how many worlds were reset
    step = ManagerBasedRlEnv.step

    def poisoned(self, action):
        if self.common_step_counter == 2:
            self.sim.data.qvel[1, :] = float("nan")
        return step(self, action)

    monkeypatch.setattr(ManagerBasedRlEnv, "step", poisoned)
    run = run_train(tmp_path, "iterations=2", "env.num_envs=4", "agent.num_steps_per_env=4", "export_onnx=false")
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["sim/nan_resets"] for r in rows] == [1.0, 0.0]
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("it ")]
    assert "nan resets 1" in lines[0] and "nan resets" not in lines[1]
