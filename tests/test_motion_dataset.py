"""Motion datasets: folders, globs and manifests of clips; per-clip weights, adaptive sampling and
statistics; training on a set, per-clip evaluation, the clips in the export and in sim2sim."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir

import locomimic
from locomimic.conf import CONF_DIR
from locomimic.motions import MotionFormatError, load_npz, save_npz
from locomimic.motions.dataset import load_clips, resolve_clips, select_clips
from locomimic.motions.synth import default_walk_clip_path
from tracking_cfg import quiet_tracking_cfg

FIELDS = ("joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w")
LENGTHS = {"a.npz": (50.0, 2.0), "b.npz": (25.0, 3.0), "c.npz": (10.0, 4.0)}
"""The three clips: fps and seconds, all cut from the synthesized walk."""


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> Path:
    """A folder of three clips of the synthesized walk, of different lengths and frame rates (every
    1st, 2nd, 5th frame of the 50 fps walk)."""
    walk = load_npz(default_walk_clip_path())
    folder = tmp_path_factory.mktemp("clips")
    for name, (fps, seconds) in LENGTHS.items():
        stride = int(walk.fps / fps)
        frames = slice(0, int(seconds * walk.fps) + 1, stride)
        part = dataclasses.replace(walk, fps=fps, **{f: getattr(walk, f)[frames] for f in FIELDS})
        save_npz(part, folder / name)
    return folder


def manifest(folder: Path, entries: list, name: str = "set.yaml") -> Path:
    path = folder / name
    path.write_text(json.dumps({"clips": entries}) if name.endswith(".json") else yaml.safe_dump({"clips": entries}))
    return path


def tracking_env(motion_file, num_envs: int = 4, **command):
    cfg = quiet_tracking_cfg(pushes=False, **command)
    cfg.motion_file = motion_file
    return locomimic.make("Tracking-Flat-G1", num_envs=num_envs, cfg=cfg)


# ---------------------------------------------------------------------- naming the clips
def test_folder_glob_manifest_and_list_name_the_clips(clips, tmp_path):
    folder = resolve_clips(str(clips))
    assert [c.name for c in folder] == ["a.npz", "b.npz", "c.npz"] and {c.weight for c in folder} == {1.0}
    assert [c.name for c in resolve_clips(str(clips / "[ab].npz"))] == ["a.npz", "b.npz"]
    sub = tmp_path / "sets"
    sub.mkdir()
    path = manifest(sub, [{"file": str(clips / "a.npz"), "weight": 2},
                          {"file": str(clips / "b.npz"), "frames": [10, 50]},
                          str(clips / "c.npz")])  # an entry may be just the file
    specs = resolve_clips(path)
    assert [(c.name, c.weight, c.frames) for c in specs] == [("a.npz", 2.0, None), ("b.npz[10:50]", 1.0, (10, 50)),
                                                             ("c.npz", 1.0, None)]
    relative = manifest(clips, [{"file": "a.npz"}, {"file": "b.npz", "weight": 0.5}], "rel.json")
    assert [(c.path, c.weight) for c in resolve_clips(relative)] == [(clips / "a.npz", 1.0), (clips / "b.npz", 0.5)]
    mixed = resolve_clips([str(clips / "c.npz"), str(relative)])
    assert [c.name for c in mixed] == ["c.npz", "a.npz", "b.npz"]
    assert [c.name for c in select_clips(specs, ["b.npz*", "c.*"])] == ["b.npz[10:50]", "c.npz"]
    held_out = [dataclasses.replace(c, weight=0.0) if c.name == "c.npz" else c for c in specs]
    assert [(c.name, c.weight) for c in select_clips(held_out, ["c.npz"])] == [("c.npz", 1.0)]  # evaluated alone
    with pytest.raises(MotionFormatError, match=r"clips=\['walk\*'\]: no clip of the dataset matches"):
        select_clips(specs, ["walk*"])
    # the same file in two folders: named by their paths below the common folder
    for d in ("x", "y"):
        (tmp_path / d).mkdir()
        (tmp_path / d / "a.npz").write_bytes((clips / "a.npz").read_bytes())
    assert [c.name for c in resolve_clips([str(tmp_path / "x"), str(tmp_path / "y")])] == ["x/a.npz", "y/a.npz"]
    clip = load_clips(specs[1:2], load_npz)[0]
    whole = load_npz(clips / "b.npz")
    assert clip.num_frames == 40 and (clip.joint_pos == whole.joint_pos[10:50]).all()


@pytest.mark.parametrize(("entry", "message"), [
    ({"file": "missing.npz"}, r"clips\[1\]: field file: missing.npz: no such file"),
    ({"file": "b.npz", "weight": -1}, r"clips\[1\]: field weight: expected a number >= 0, found -1"),
    ({"file": "b.npz", "wieght": 2}, r"clips\[1\]: unknown key 'wieght' \(expected file, weight, frames\)"),
    ({"file": "b.npz", "frames": [50, 10]}, r"clips\[1\]: field frames: expected \[start, end\] with 0 <= start < end"),
    ({"file": "b.npz", "frames": [10, 500]}, r"clips\[1\]: field frames: \[10, 500\] is outside b.npz's 76 frames"),
    ({"file": "a.npz"}, r"clips\[1\]: a.npz is named twice \(also by .*clips\[0\]\)"),
])
def test_bad_manifest_entries_name_the_manifest_entry_and_field(clips, tmp_path, entry, message):
    path = manifest(tmp_path, [{"file": str(clips / "a.npz")}, {**entry, "file": str(clips / entry["file"])}
                               if entry["file"] != "missing.npz" else entry])
    with pytest.raises(MotionFormatError, match=rf"^{path}: {message}") as e:
        load_clips(resolve_clips(path), load_npz)  # the frame range is checked against the file
    assert "\n" not in str(e.value)


def test_bad_datasets_fail_in_one_line(clips, tmp_path):
    (tmp_path / "empty").mkdir()
    cases = [
        (str(tmp_path / "empty"), "the folder holds no .npz clip"),
        (str(clips / "z*.npz"), "the pattern matches no file"),
        (str(manifest(tmp_path, [{"file": str(clips / "a.npz"), "weight": 0}])), "every clip has weight 0"),
    ]
    (tmp_path / "top.yaml").write_text("clip:\n  - a.npz\n")
    cases.append((str(tmp_path / "top.yaml"), r"unknown key\(s\) \['clip'\] \(expected 'clips'\)"))
    (tmp_path / "broken.json").write_text("{clips: ")
    cases.append((str(tmp_path / "broken.json"), "broken.json: not a readable manifest"))
    for motion_file, message in cases:
        with pytest.raises(MotionFormatError, match=message):
            resolve_clips(motion_file)
    with pytest.raises(MotionFormatError, match="weight 0"):  # the env refuses it at start-up the same way
        tracking_env(cases[2][0], num_envs=1)


def test_a_bad_manifest_is_refused_with_the_config_before_the_env_is_built(tmp_path, monkeypatch):
    from locomimic.envs import ManagerBasedRlEnvCfg
    from locomimic.envs.manager_based_rl_env_cfg import check_env_cfg
    from locomimic.tasks.tracking.tracking_env_cfg import TrackingEnvCfg

    path = manifest(tmp_path, [{"file": "missing.npz"}])
    cfg = TrackingEnvCfg(motion_file=str(path))
    monkeypatch.setattr("locomimic.sim.Simulation.__init__", lambda *a, **k: pytest.fail("the simulator was started"))
    with pytest.raises(MotionFormatError, match=rf"^{path}: clips\[0\]: field file: missing.npz: no such file"):
        check_env_cfg(cfg)
    assert ManagerBasedRlEnvCfg.check(cfg) is None  # the base hook checks nothing


# ---------------------------------------------------------------------- sampling and statistics
def test_weights_are_honoured_over_many_resets(clips, tmp_path):
    """Adaptive sampling (the default) with failures in clip 0: each clip keeps its weight's share of the starts."""
    path = manifest(tmp_path, [{"file": str(clips / n), "weight": w} for n, w in (("a.npz", 1), ("b.npz", 2),
                                                                                   ("c.npz", 5))])
    env = tracking_env(str(path), num_envs=64)
    cmd = env.command_manager.get_term("motion")
    assert cmd.clip_names == ["a.npz", "b.npz", "c.npz"] and cmd.motion.num_clips == 3
    torch.manual_seed(0)
    everyone = torch.ones(64, dtype=torch.bool)
    counts = torch.zeros(3)
    for _ in range(60):
        cmd.reset(everyone, terminated=cmd.clip_ids == 0)  # every episode on clip 0 fails
        cmd.compute(env.step_dt)
        counts += torch.bincount(cmd.clip_ids, minlength=3)
    share = counts / counts.sum()
    torch.testing.assert_close(share, torch.tensor([1 / 8, 2 / 8, 5 / 8]), atol=0.02, rtol=0)
    assert cmd.sampler.failures[: cmd.sampler.bins_per_clip[0]].sum() > 0


def test_per_clip_adaptive_sampling_moves_its_own_bins(clips):
    env = tracking_env(str(clips))
    cmd = env.command_manager.get_term("motion")
    s = cmd.sampler
    assert s.bins_per_clip.tolist() == [2, 3, 4]  # 1 s bins of the 2, 3 and 4 s clips
    before = cmd.sampling_probabilities.clone()
    torch.testing.assert_close(before, torch.tensor([1 / 6] * 2 + [1 / 9] * 3 + [1 / 12] * 4))
    cmd.clip_ids.copy_(torch.tensor([1, 1, 2, 0]))
    cmd.set_motion_time(torch.tensor([2.5, 2.6, 0.5, 0.5]))
    cmd.reset(torch.tensor([True, True, False, False]), torch.ones(4, dtype=torch.bool))  # clip 1 fails at 2.5 s
    cmd.compute(env.step_dt)
    p = cmd.sampling_probabilities
    torch.testing.assert_close(p[:2], before[:2])  # clip 0: untouched
    torch.testing.assert_close(p[5:], before[5:])  # clip 2: untouched
    # clip 1's last bin, and the default kernel's (3 bins, lambda 0.8) two before it, mixed with 10 % uniform,
    # at its weight's share of the starts
    kernel = torch.tensor([0.64, 0.8, 1.0])
    torch.testing.assert_close(p[2:5], (0.9 * kernel / kernel.sum() + 0.1 / 3) / 3)


def test_per_clip_statistics_are_logged_aggregated(clips):
    env = tracking_env(str(clips))
    cmd = env.command_manager.get_term("motion")
    env.reset()
    dt = env.step_dt
    cmd.clip_ids.copy_(torch.tensor([0, 1, 2, 2]))
    cmd.steps.copy_(torch.tensor([10, 20, 30, 40]))
    everyone = torch.ones(4, dtype=torch.bool)
    cmd.reset(everyone, terminated=torch.tensor([True, False, True, False]))
    cmd.compute(dt)
    assert cmd.segments.ended.all() and cmd.segments.failed.tolist() == [True, False, True, False]
    summary = env.log_summary()
    assert summary["clips/seen"] == 3
    assert summary["clips/length_min_s"] == pytest.approx(10 * dt)
    assert summary["clips/length_mean_s"] == pytest.approx((10 + 20 + 35) / 3 * dt)
    assert summary["clips/failure_rate_mean"] == pytest.approx(0.5) and summary["clips/failure_rate_max"] == 1.0
    assert (summary["clips/worst1_id"], summary["clips/worst2_id"], summary["clips/worst3_id"]) == (0, 2, 1)
    assert len(summary) == 11  # the same keys for 3 clips or 1000
    assert env.log_summary() == {"clips/seen": 0.0}  # since the last call
    # a clip that runs out ends its segment too, without a failure
    cmd.clip_ids.copy_(torch.tensor([0, 0, 0, 0]))
    cmd.set_motion_time(cmd.motion.durations[cmd.clip_ids])
    cmd.steps.fill_(99)
    cmd.compute(dt)
    assert cmd.segments.ended.all() and not cmd.segments.failed.any() and (cmd.segments.clip == 0).all()
    assert env.log_summary()["clips/failure_rate_max"] == 0.0
    single = tracking_env(str(clips / "a.npz"), num_envs=1)
    assert single.log_summary() == {}  # one clip: the episode statistics say it all


# ---------------------------------------------------------------------- train, evaluate, export, deploy
@pytest.fixture(scope="module")
def run(clips, tmp_path_factory) -> Path:
    from locomimic.cli.train import train

    root = tmp_path_factory.mktemp("runs")
    path = manifest(root, [{"file": str(clips / "a.npz")}, {"file": str(clips / "b.npz"), "frames": [0, 50]},
                           {"file": str(clips / "c.npz"), "weight": 2}])
    args = [f"runs_root={root}", "device=cpu", "logger=none", "task=Tracking-Flat-G1", "env.num_envs=4",
            "agent.num_steps_per_env=8", "iterations=2", "env.episode_length_s=0.2", f"+env.motion_file={path}"]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="train", overrides=args)
    return train(cfg, args, "ppo")


def test_a_dataset_trains_and_logs_per_clip_figures(run):
    from locomimic.export import read_metadata

    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [1, 2]
    assert any(r.get("clips/seen", 0) >= 1 for r in rows)
    for r in rows:
        if "clips/length_min_s" in r:
            assert 0 < r["clips/length_min_s"] <= r["clips/length_mean_s"] <= 0.2 + 1e-6
    meta = read_metadata(run / "policy.onnx")
    assert meta["motion_clips"] == "a.npz,b.npz[0:50],c.npz" and meta["motion_files"] == "a.npz,b.npz,c.npz"


def test_eval_reports_every_clip_and_the_dataset_means(run):
    from locomimic.cli.eval import eval_env_overrides, evaluate, format_report
    from locomimic.cli.runners import load_run
    from locomimic.registry import get_task

    over = eval_env_overrides(get_task("Tracking-Flat-G1").env_cfg(), pushes=False, sampling="sequence")
    env, runner, _ = load_run(run, device="cpu", num_envs=2, env_overrides=over)
    result = evaluate(env, runner, episodes=2, seed=0)
    assert evaluate(env, runner, episodes=2, seed=0) == result  # the sequence starts over: deterministic
    clips = result["clips"]
    assert list(clips) == ["a.npz", "b.npz[0:50]", "c.npz"]  # 2 worlds, 3 clips: every clip played
    for name, v in clips.items():
        assert v["segments"] >= 1 and 0 < v["mean_length_s"] <= min(v["clip_length_s"], 0.2) + 1e-6, name
        assert 0 <= v["failure_rate"] <= 1 and v["tracking"]["error_body_pos"] >= 0
    assert clips["b.npz[0:50]"]["clip_length_s"] == pytest.approx(49 / 25)
    dataset = result["dataset"]
    assert dataset["clips"] == dataset["of"] == 3
    assert dataset["mean_return"] == pytest.approx(sum(v["mean_return"] for v in clips.values()) / 3)
    assert dataset["tracking"]["error_joint_pos"] == pytest.approx(
        sum(v["tracking"]["error_joint_pos"] for v in clips.values()) / 3)
    report = format_report({**result, "tracking_units": result["tracking_units"]}).splitlines()
    table = report[report.index(next(line for line in report if line.startswith("clip "))):]
    assert [line.split()[0] for line in table[1:]] == ["a.npz", "b.npz[0:50]", "c.npz", "dataset"]
    assert "body_pos m" in table[0]


def test_eval_command_selects_clips(run, tmp_path):
    out = tmp_path / "eval.json"
    proc = subprocess.run(
        [sys.executable, "-m", "locomimic.cli.eval", f"run_dir={run}", "num_envs=2", "device=cpu", f"output={out}",
         "clips=[b.npz*,c.npz]"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert list(result["clips"]) == ["b.npz[0:50]", "c.npz"] and result["sampling"] == "sequence"
    assert "dataset mean" in proc.stdout and "b.npz[0:50]" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "locomimic.cli.eval", f"run_dir={run}", "device=cpu", "clips=[zz*]"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "clips=['zz*']: no clip of the dataset matches" in proc.stderr


def test_play_selects_clips_as_eval_does(run):
    play = [sys.executable, "-m", "locomimic.cli.play", f"run_dir={run}", "num_envs=2", "device=cpu", "steps=3"]
    proc = subprocess.run([*play, "clips=[c.npz]"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "episodes" in proc.stdout, proc.stderr
    proc = subprocess.run([*play, "clips=[zz*]"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "clips=['zz*']: no clip of the dataset matches" in proc.stderr


def test_sim2sim_takes_any_clip_of_the_set(run, clips, tmp_path):
    from locomimic.deploy import Sim2Sim

    policy = run / "policy.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clip of the set: no warning
        ranged = Sim2Sim(policy, motion=f"{clips / 'b.npz'}[0:50]")
        Sim2Sim(policy, motion=clips / "c.npz")
    assert ranged.reference.num_frames == 50
    other = save_npz(load_npz(clips / "a.npz"), tmp_path / "other.npz")
    with pytest.warns(UserWarning, match=r"--motion .*other.npz: not one of the clips policy.onnx was trained on "
                                         r"\(a.npz, b.npz\[0:50\], c.npz\)"):
        Sim2Sim(policy, motion=other)
    with pytest.raises(MotionFormatError, match=r"frames \[0, 900\] are outside the clip's 76 frames"):
        Sim2Sim(policy, motion=f"{clips / 'b.npz'}[0:900]")
