"""A new user's first hour: summaries say what was checked, short off-policy runs say they trained nothing,
PPO keeps its hands off the user's git state unless asked, figures carry their labels."""

from __future__ import annotations

import pytest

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
