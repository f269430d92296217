"""Reliability probes of ``locomimic-train``: stops keep the run, resumed logs hold each iteration once,
a checkpoint of another run is named as such, a failed start changes nothing, writes are atomic."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from locomimic.utils.config import ConfigError
from locomimic.utils.files import atomic_open, write_text_atomic
from tests.test_cli import run_train

SMALL = ("env.num_envs=2", "agent.num_steps_per_env=4", "agent.algorithm.num_mini_batches=1",
         "agent.algorithm.num_learning_epochs=1")


def _iterations(run: Path) -> list[int]:
    return [json.loads(line)["iteration"] for line in (run / "metrics.jsonl").read_text().splitlines()]


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)])
def test_termination_signal_saves_the_iterations_done(tmp_path, sig, code):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "locomimic.cli.train", "task=Cartpole", "iterations=100000", f"runs_root={tmp_path}",
         "logger=none", "agent.save_interval=100000", *SMALL],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
    )
    lines = []
    try:
        for line in proc.stdout:  # wait for three finished iterations
            lines.append(line)
            if line.startswith("it ") and line.split()[1].startswith("3/"):
                break
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    out = "".join(lines) + out
    assert proc.returncode == code, out
    run = next((tmp_path / "Cartpole" / "ppo").iterdir())
    saved = sorted(run.glob("model_*.pt"))
    assert saved, out  # no periodic checkpoint was due: this one is the signal's
    assert int(saved[-1].stem.split("_")[1]) >= 2  # the signal may land between the line of 3 and its end
    assert f"resume=true run_dir={run}" in out
    if sig != signal.SIGINT:
        assert f"stopped by {signal.Signals(sig).name}" in out


def test_resume_drops_the_rows_past_the_checkpoint(tmp_path):
    run = run_train(tmp_path, "iterations=5", "agent.save_interval=2", *SMALL, logger="tensorboard")
    assert _iterations(run) == [1, 2, 3, 4, 5]
    (run / "model_5.pt").unlink()  # saved at 4, killed at 5: row 5 is not covered by a checkpoint
    run_train(tmp_path, "resume=true", f"run_dir={run}", "iterations=2", logger="tensorboard")
    assert _iterations(run) == [1, 2, 3, 4, 5, 6]  # each iteration once; 5 is the resumed run's own
    dropped = run / "metrics.dropped_after_4.jsonl"
    assert [json.loads(line)["iteration"] for line in dropped.read_text().splitlines()] == [5]

    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run))
    events.Reload()
    tag = next(t for t in events.Tags()["scalars"] if t.startswith("Loss/"))
    assert [e.step for e in events.Scalars(tag)] == [0, 1, 2, 3, 4, 5]


def test_resume_of_another_agents_checkpoint_names_both(tmp_path):
    ppo = run_train(tmp_path, "iterations=1", *SMALL)
    sac = run_train(tmp_path, "agent=sac", "iterations=2", "env.num_envs=2")
    (ppo / "model_9.pt").write_bytes((sac / "model_2.pt").read_bytes())
    before = _snapshot(ppo)
    with pytest.raises(ConfigError) as e:
        run_train(tmp_path, "resume=true", f"run_dir={ppo}")
    message = str(e.value)
    assert "was written by sac (obs policy 4; actions 1); this run is ppo (obs policy 4; actions 1)" in message
    assert "damaged" not in message
    assert _snapshot(ppo) == before  # a failed start changes nothing in the run folder


def test_resume_from_a_damaged_checkpoint_changes_nothing(tmp_path):
    run = run_train(tmp_path, "iterations=1", *SMALL, logger="tensorboard")
    (run / "model_7.pt").write_bytes(b"not a checkpoint")
    (run / "metrics.jsonl").unlink()
    before = _snapshot(run)
    with pytest.raises(ConfigError, match="model_7.pt could not be read.*move the damaged file away"):
        run_train(tmp_path, "resume=true", f"run_dir={run}", logger="tensorboard")
    assert _snapshot(run) == before  # no empty metrics.jsonl, no new events file


def test_checkpoint_of_other_widths_is_named(tmp_path):
    from locomimic.rl.checkpoint import CheckpointMismatch, load_checkpoint, save_checkpoint

    path = save_checkpoint({"iter": 1}, tmp_path / "model_1.pt", sig={"agent": "ppo", "obs": {"policy": 160},
                                                                       "actions": 29})
    with pytest.raises(CheckpointMismatch, match=r"written by ppo \(obs policy 160; actions 29\); this run is "
                                                 r"ppo \(obs policy 4; actions 1\)"):
        load_checkpoint(path, sig={"agent": "ppo", "obs": {"policy": 4}, "actions": 1})
    assert load_checkpoint(path, sig={"agent": "ppo", "obs": {"policy": 160}, "actions": 29})["iter"] == 1


def test_new_run_that_fails_to_start_leaves_no_folder(tmp_path):
    with pytest.raises(ConfigError, match="agent config"):
        run_train(tmp_path, "iterations=1", "+agent.algorithm.no_such_key=1", *SMALL)
    assert not list(tmp_path.rglob("config.yaml"))


def test_atomic_write_keeps_the_old_file_when_the_write_fails(tmp_path):
    path = write_text_atomic(tmp_path / "config.yaml", "old: 1\n")
    with pytest.raises(RuntimeError):
        with atomic_open(path) as f:
            f.write("new: 2\n")
            raise RuntimeError("disk full halfway")
    assert path.read_text() == "old: 1\n"
    assert [p.name for p in tmp_path.iterdir()] == ["config.yaml"]  # no temporary file left


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in read-only folders")
def test_unwritable_path_is_one_line(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(ConfigError, match="cannot write .*config.yaml"):
            write_text_atomic(locked / "config.yaml", "x: 1\n")
    finally:
        locked.chmod(0o700)


def test_full_disk_is_one_line_and_leaves_nothing(tmp_path, monkeypatch):
    import locomimic.utils.files as files

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(ConfigError, match=r"cannot write .*config.yaml: No space left on device"):
        write_text_atomic(tmp_path / "config.yaml", "x: 1\n")
    assert not any(tmp_path.iterdir())


def test_checkpoint_save_is_atomic_on_a_full_disk(tmp_path, monkeypatch):
    import locomimic.utils.files as files
    from locomimic.rl.checkpoint import load_checkpoint, save_checkpoint

    path = save_checkpoint({"iter": 1}, tmp_path / "model_1.pt")
    monkeypatch.setattr(files.os, "fsync", lambda fd: (_ for _ in ()).throw(OSError(28, "No space left on device")))
    with pytest.raises(ConfigError, match="No space left on device"):
        save_checkpoint({"iter": 2, "w": torch.zeros(10)}, path)
    assert load_checkpoint(path)["iter"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["model_1.pt"]


def test_signal_during_the_last_save_is_held(tmp_path):
    from locomimic.utils import signals

    start = time.monotonic()
    with pytest.raises(signals.Terminated):
        with signals.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # the block runs to its end
            (tmp_path / "done").write_text("1")
    assert (tmp_path / "done").read_text() == "1"
    assert time.monotonic() - start < 5


def test_env_config_with_numpy_numbers_is_written():
    """A config holding numpy numbers (a robot's gains computed with numpy) still writes env_config.yaml."""
    import numpy as np
    import yaml

    from locomimic.utils.config import cfg_to_dict

    text = yaml.safe_dump(cfg_to_dict({"kp": np.float64(40.0), "n": np.int64(3), "on": np.bool_(True), "s": 2.5}))
    assert yaml.safe_load(text) == {"kp": 40.0, "n": 3, "on": True, "s": 2.5}


def test_a_full_disk_while_logging_is_one_line(tmp_path):
    from locomimic.rl.logger import MetricLogger

    logger = MetricLogger(tmp_path / "run", backend="none")
    logger.log({"x": 1.0}, 1)

    class Full:
        def write(self, text):
            raise OSError(28, "No space left on device")

        def flush(self):
            pass

        def close(self):
            pass

    logger._jsonl = Full()
    with pytest.raises(ConfigError, match=r"cannot write .*metrics.jsonl: No space left on device"):
        logger.log({"x": 2.0}, 2)
