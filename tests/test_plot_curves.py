"""benchmarks/plot_curves.py reads both log formats and finds when episodes reach full length."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import yaml

_SPEC = importlib.util.spec_from_file_location(
    "plot_curves", Path(__file__).resolve().parents[1] / "benchmarks" / "plot_curves.py")
plot_curves = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(plot_curves)

ENV = {"scene": {"num_envs": 4}, "sim": {"timestep": 0.005}, "decimation": 4, "episode_length_s": 1.0}  # 50 steps


def _run_dir(tmp_path: Path, name: str, agent: dict) -> Path:
    run = tmp_path / name
    run.mkdir()
    (run / "config.yaml").write_text(yaml.safe_dump({"agent": agent}))
    (run / "env_config.yaml").write_text(yaml.safe_dump(ENV))
    return run


def test_metrics_jsonl_run(tmp_path):
    run = _run_dir(tmp_path, "sac", {"runner": "sac"})
    rows = [{"iteration": 1, "episode/count": 0.0}]  # no episode ended yet: not a point of the curve
    rows += [{"iteration": it, "episode/count": 2.0, "episode/return": float(it), "episode/length": length}
             for it, length in ((10, 20.0), (20, 47.6), (30, 48.0))]
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
    curve = plot_curves.load_run(run)
    assert curve["env_steps"] == [40, 80, 120] and curve["max_length"] == 50
    summary = plot_curves.summarize(curve)
    assert summary["full_length_env_steps"] == 80 and summary["final_return"] == 30.0  # 47.6 >= 0.95 * 50
    assert summary["full_length_wall_s"] is None

    several = _run_dir(tmp_path, "sac2", {"runner": "sac", "num_steps_per_iteration": 2})  # 2 steps per env
    (several / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
    assert plot_curves.load_run(several)["env_steps"] == [80, 160, 240]

    resumed = _run_dir(tmp_path, "resumed", {"runner": "sac"})  # resumed at iteration 10 after a crash at 30
    rows += [{"iteration": 20, "episode/count": 1.0, "episode/return": -1.0, "episode/length": 10.0}]
    (resumed / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
    assert plot_curves.load_run(resumed)["return"] == [10.0, -1.0, 30.0]


def test_episode_limit_is_the_envs(tmp_path):
    run = _run_dir(tmp_path, "odd", {"runner": "sac"})
    (run / "env_config.yaml").write_text(yaml.safe_dump({**ENV, "episode_length_s": 1.01}))
    (run / "metrics.jsonl").write_text("")
    assert plot_curves.load_run(run)["max_length"] == 51  # ceil(1.01 / 0.02), as ManagerBasedRlEnv rounds


def test_ppo_run_and_png(tmp_path):
    run = _run_dir(tmp_path, "ppo", {"runner": "ppo", "num_steps_per_env": 24})
    rows = [{"iteration": it + 1, "time_s": 60.0 * it, "episode/count": 3.0, "episode/return": it * 2.0,
             "episode/length": length} for it, length in enumerate((10.0, 30.0, 49.0))]
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
    curve = plot_curves.load_run(run)
    assert curve["env_steps"] == [96, 192, 288] and curve["length"] == [10.0, 30.0, 49.0]
    summary = plot_curves.summarize(curve)
    assert summary["full_length_env_steps"] == 288 and summary["full_length_wall_s"] == 120.0

    png, table = tmp_path / "curves.png", tmp_path / "curves.json"
    plot_curves.main([str(png), f"PPO={run}", "--json", str(table)])
    assert png.stat().st_size > 0 and json.loads(table.read_text())["PPO"]["final_length"] == 49.0


def test_smoothing_weights_points_by_their_episodes():
    run = {"env_steps": [1, 2, 3], "return": [1.0, 4.0, 10.0], "length": [10.0, 40.0, 60.0],
           "episodes": [1.0, 3.0, 0.5], "wall_s": None, "max_length": 50}
    smoothed = plot_curves.smooth(run, 2)
    assert smoothed["return"] == [1.0, (1.0 + 12.0) / 4, (12.0 + 5.0) / 3.5]
    assert smoothed["length"][1] == (10.0 + 120.0) / 4 and run["length"][1] == 40.0  # the input is kept
    assert plot_curves.summarize(run)["full_length_env_steps"] == 3  # one short-weighted spike
    assert plot_curves.summarize(smoothed)["full_length_env_steps"] is None  # (120 + 30) / 3.5 < 47.5
    assert plot_curves.smooth(run, 1) is run


def test_each_run_draws_its_own_labelled_episode_limit_and_the_figure_is_titled(tmp_path):
    import matplotlib.pyplot as plt

    rows = [{"iteration": 1, "episode/count": 1.0, "episode/return": 1.0, "episode/length": 20.0}]
    runs = {}
    for label, task, seconds in (("cartpole", "Cartpole", 1.0), ("walker", "PassiveWalker", 2.0)):  # 50, 100 steps
        run = _run_dir(tmp_path, label, {"runner": "ppo"})
        (run / "config.yaml").write_text(yaml.safe_dump({"task": task, "agent": {"runner": "ppo"}}))
        (run / "env_config.yaml").write_text(yaml.safe_dump({**ENV, "episode_length_s": seconds}))
        (run / "metrics.jsonl").write_text(json.dumps(rows[0]))
        runs[label] = plot_curves.load_run(run)
    assert [r["max_length"] for r in runs.values()] == [50, 100] and runs["walker"]["task"] == "PassiveWalker"

    fig = plot_curves.plot(runs)
    ax_len = fig.axes[1]
    limits = {line.get_label(): line.get_ydata()[0] for line in ax_len.get_lines() if "episode limit" in line.get_label()}
    assert limits == {"cartpole: episode limit (50 steps)": 50, "walker: episode limit (100 steps)": 100}
    assert "episode limit" in "".join(t.get_text() for t in ax_len.get_legend().get_texts())
    assert fig.get_suptitle().startswith("Cartpole, PassiveWalker: ")
    plt.close(fig)

    one = plot_curves.plot({"a": runs["walker"], "b": runs["walker"]}, title="Two seeds")
    labels = [line.get_label() for line in one.axes[1].get_lines() if "episode limit" in line.get_label()]
    assert labels == ["episode limit (100 steps)"] and one.get_suptitle() == "Two seeds"
    plt.close(one)
