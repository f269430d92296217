"""A new user's first hour: summaries say what was checked, short off-policy runs say they trained nothing,
PPO keeps its hands off the user's git state unless asked, figures carry their labels."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from toy_envs import PointMassEnv

from locomimic.tasks.passive_walker.curriculum import plots, summarize
from locomimic.tasks.passive_walker.curriculum.pipeline import final_check, verdict, walks

# ---------------------------------------------------------------------- the walker pipeline's summary
WALKER = {"worlds": 2, "falls": 0, "distance_m": 0.4}


def _summary(check: dict) -> dict:
    """The fields ``format_summary`` reads, of a run whose final policy gave ``check``."""
    episode = {"episode_s": check["checked_s"], "falls": check["falls"], "worlds": check["worlds"],
               "distance_m": check["distance_m"]}  # fmt: skip
    return {
        "total_s": 60.0, "timing_s": {"demos": 10.0}, "demo_pairs": 480, "demo_collect_s": 1.0, "bc": [],
        "ppo": [{"label": "bc-seeded", "progress_per_step": 0.02, "progress_std": 0.0, "falls": 0,
                 "steps_to_stable": "0", "wall_s": 30.0}],
        "episode_s": check["checked_s"], "final_check": check, "run_dir": "runs/x",
        "sim2sim": {**episode, "distance_difference_m": 0.0, "training_env": episode},
    }  # fmt: skip


def test_a_short_horizon_without_a_fall_is_not_called_walking():
    check = final_check(WALKER, checked_s=0.5)  # --quick's episode; the task's is 10 s
    assert check["task_episode_s"] == 10.0 and not walks(check)
    line = next(x for x in summarize(_summary(check)).splitlines() if "final policy" in x)
    assert "walks" not in line and "walking was not checked" in line
    assert "over the 0.5 s checked" in line and "the task's 10 s episode" in line  # what was checked, against what


def test_the_task_s_full_episode_without_a_fall_walks():
    check = final_check(WALKER, checked_s=10.0)
    assert walks(check) and verdict(check) == "walks the task's full 10 s episode: no fall in 2 of 2 worlds, 0.40 m"


@pytest.mark.parametrize("checked_s", [0.5, 10.0])
def test_a_fall_does_not_walk_whatever_the_horizon(checked_s):
    check = final_check({**WALKER, "falls": 1}, checked_s=checked_s)
    assert not walks(check) and verdict(check).startswith(f"does NOT walk: 1/2 worlds fell within the {checked_s:g} s")


def test_the_bc_curves_label_both_axes(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, out: figures.append(fig))
    plots.plot_bc_curves({"mse": {"train_loss": [1.0, 0.5], "heldout_mse": [1.0, 0.6, 0.4]}}, tmp_path / "bc.png")
    (fig,) = figures
    assert all(ax.get_ylabel() and ax.get_xlabel() == "epoch" for ax in fig.axes)
    plots.plt.close(fig)


# ---------------------------------------------------------------------- the off-policy runners' console
def _sac(tmp_path, **overrides):
    from test_sac import SMALL

    from locomimic.agents.sac import make_runner

    env = PointMassEnv(4, seed=0, max_episode_length=20)
    return make_runner(env, {**SMALL, "log_interval": 10, **overrides}, tmp_path, "cpu", logger_backend="none")


def test_a_sac_run_that_ends_before_learning_starts_says_it_trained_nothing(tmp_path, capsys, single_thread):
    _sac(tmp_path, learning_starts=20).learn(5)
    out = capsys.readouterr().out
    (line,) = [x for x in out.splitlines() if x.startswith("it ")]  # the last iteration's, of 5 < log_interval
    assert line.startswith("it     5/5") and "no update yet (learning_starts=20): the first at it 20" in line
    assert "loss" not in line
    assert "[SacRunner] ended at iteration 5 before its first update: these 5 iterations trained nothing" in out
    assert "at iteration 20: run more iterations or lower agent.learning_starts" in out
    rows = [json.loads(x) for x in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert not any(key.startswith("loss/") for row in rows for key in row)  # indeed nothing trained


def test_a_sac_run_that_updates_prints_its_losses_alpha_and_q(tmp_path, capsys, single_thread):
    _sac(tmp_path, learning_starts=2).learn(10)
    out = capsys.readouterr().out
    (line,) = [x for x in out.splitlines() if x.startswith("it ")]
    assert re.search(r"\| loss critic \S+ actor \S+ alpha \S+ \| Q \S+ \| alpha \S+ \|", line), line
    assert "no update" not in line and "trained nothing" not in out


def test_a_tdmpc2_run_says_when_it_trained_nothing_and_prints_losses_when_it_did(capsys, single_thread):
    from test_tdmpc2 import small_cfg

    from locomimic.agents.tdmpc2 import TdMpc2Runner

    runner = TdMpc2Runner(PointMassEnv(4, seed=0, max_episode_length=20), small_cfg(seed_iterations=8, log_interval=10),
                          logger_backend="none")  # fmt: skip
    runner.learn(3)
    out = capsys.readouterr().out
    (line,) = [x for x in out.splitlines() if x.startswith("it ")]
    assert "no update yet (seed_iterations=8): the first at it 8" in line and "loss" not in line
    assert "[TdMpc2Runner] ended at iteration 3 before its first update: these 3 iterations trained nothing" in out
    assert "8 steps per env (it holds 3), at iteration 8" in out

    runner.learn(7)  # iterations 4 to 10: updates from 8 on
    out = capsys.readouterr().out
    (line,) = [x for x in out.splitlines() if x.startswith("it ")]
    assert line.startswith("it    10/10") and "| loss consistency " in line and " pi " in line and "| TD target " in line
    assert "no update" not in line and "trained nothing" not in out


# ---------------------------------------------------------------------- PPO's code-state logging
def _ppo(log_dir, **overrides):
    import locomimic
    from locomimic.agents.ppo import PpoRunner, ppo_config

    cfg = {**ppo_config(), "num_steps_per_env": 4, "obs_groups": {"actor": ["policy"], "critic": ["policy"]}, **overrides}
    cfg["actor"]["hidden_dims"] = cfg["critic"]["hidden_dims"] = [8]
    return PpoRunner(locomimic.make("Cartpole", num_envs=2), cfg, log_dir=log_dir, logger_backend="tensorboard")


def test_ppo_writes_no_git_diff_into_the_run_folder_by_default(tmp_path, capsys, single_thread):
    from locomimic.agents.ppo import ppo_config

    assert ppo_config()["store_code_state"] is False
    runner = _ppo(tmp_path)
    runner.learn(1)
    assert (tmp_path / "model_1.pt").is_file() and list(tmp_path.glob("events.out.tfevents.*"))
    assert not (tmp_path / "git").exists() and "Storing git diff" not in capsys.readouterr().out


def test_ppo_stores_the_checkout_s_git_diff_when_asked(tmp_path, capsys, single_thread):
    import git

    import locomimic

    try:
        checkout = Path(git.Repo(locomimic.__file__, search_parent_directories=True).working_dir)
    except git.InvalidGitRepositoryError:
        pytest.skip("locomimic is not installed from a git checkout here")
    _ppo(tmp_path, store_code_state=True).learn(1)  # rsl-rl's writer (and the diff) open at the first learn
    diff = tmp_path / "git" / f"{checkout.name}.diff"
    assert diff.is_file() and diff.read_text().startswith("--- git commit ---\n")
    assert f"Storing git diff for '{checkout.name}'" in capsys.readouterr().out
