"""The walker's expert as a demonstrations source, and ``locomimic-pipeline passive_walker_offpolicy --quick``."""

from __future__ import annotations

import json

import pytest
import torch

import locomimic
from locomimic.cli.pipeline import main
from locomimic.rl.demos import Demonstrations, DemoSpec
from locomimic.tasks.passive_walker.curriculum.demos import collect_transitions


@pytest.fixture(autouse=True, scope="module")
def restore_torch_threads():
    n = torch.get_num_threads()
    yield
    torch.set_num_threads(n)  # the pipeline sets its own (torch_threads)


def test_fsm_expert_transitions_are_its_targets_in_the_envs_layout():
    env = locomimic.make("PassiveWalker", num_envs=4, device="cpu", seed=0)
    demos = collect_transitions(env, 4 * 30)
    assert (demos.steps, demos.num_worlds) == (30, 4) and demos.obs_dims == {"policy": 11, "expert": 3}
    assert torch.equal(demos.action, demos.obs["expert"]), "without noise the executed action is the expert's target"
    assert set(demos.action[..., 0].unique().tolist()) <= {-0.5, 0.5} and not demos.terminated.any()
    assert torch.all(demos.obs["policy"][..., 0] == 0), "the walker's policy layout: slide_x zeroed"
    noisy = collect_transitions(locomimic.make("PassiveWalker", num_envs=4, device="cpu", seed=0), 4 * 30, (0.1, 0.0, 0.0))
    assert not torch.equal(noisy.action[..., 0], noisy.obs["expert"][..., 0])
    assert torch.equal(noisy.action[..., 1:], noisy.obs["expert"][..., 1:]), "noise only where asked"


def test_quick_offpolicy_pipeline_writes_its_artefacts(tmp_path):
    out = tmp_path / "run"
    assert main(["passive_walker_offpolicy", "--quick", "--out", str(out)]) == 0
    for name in ("config.yaml", "offpolicy_demos.npz", "offpolicy_table.md", "offpolicy_final_eval.md", "summary.json",
                 "offpolicy_curves_sac.png", "offpolicy_curves_meansac.png", "offpolicy_curves_tdmpc2.png"):  # fmt: skip
        assert (out / name).is_file(), name
    demos = Demonstrations.load(out / "offpolicy_demos.npz", DemoSpec("PassiveWalker", {"policy": 11}, 3))
    assert len(demos) == 8 * 40 and demos.source == "fsm expert"
    summary = json.loads((out / "summary.json").read_text())
    labels = [r["label"] for r in summary["rows"]]
    assert labels == ["SAC seeded", "SAC scratch", "MeanSAC seeded", "MeanSAC scratch", "TD-MPC2 seeded", "TD-MPC2 scratch"]
    assert summary["env_steps_per_run"] == 6 * 4
    for agent in ("sac", "meansac", "tdmpc2"):
        for arm in ("seeded", "scratch"):
            assert list((out / "offpolicy" / f"{agent}-{arm}-seed0").glob("model_6.pt")), (agent, arm)
            evals = summary["evals"][f"{agent}-{arm}-seed0"]
            assert [steps for steps, _ in evals] == [0, 12], "every started evaluation ran to its end"
    assert "| TD-MPC2 seeded |" in (out / "offpolicy_table.md").read_text()
