"""One run over two processes (torchrun, gloo on the CPU): learners stay identical, seeds differ, rank 0 alone writes.

Both tests launch the real ``torchrun``. :func:`test_cli_ppo_rank0_alone_writes` runs the ``locomimic-train``
entry point; the other tests share one launch of this file as a worker (:func:`_worker`), which calls
``train`` for PPO, SAC and TD-MPC2 and saves every rank's learner before and after ``learn``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

# Tiny learners; enough iterations that every update path (actor, alpha, policy prior, normalisers) runs.
AGENTS = {
    "ppo": ["iterations=2", "agent.num_steps_per_env=8"],
    "sac": [
        "iterations=5", "agent.actor_hidden_dims=[16,16]", "agent.critic_hidden_dims=[16,16]", "agent.batch_size=32",
        "agent.learning_starts=2", "agent.num_updates_per_iteration=2",
    ],
    "tdmpc2": [
        "iterations=6", "agent.latent_dim=16", "agent.enc_dim=16", "agent.mlp_dim=16", "agent.num_bins=11",
        "agent.horizon=2", "agent.batch_size=16", "agent.updates_per_collect=1", "agent.seed_iterations=3",
        "agent.buffer_size=400", "agent.mppi_iterations=1", "agent.num_samples=16", "agent.num_pi_trajs=2",
        "agent.num_elites=4", "agent.normalize_obs=true",
    ],
}
PER_RANK_STATE = {"generator", "infos"}  # a SAC checkpoint's sampling stream is its rank's own
TRAINED = {  # checkpoint paths that only a gradient step changes (normaliser statistics change without one)
    "ppo": ["/actor_state_dict/mlp.0.weight", "/critic_state_dict/mlp.0.weight"],
    "sac": ["/algorithm/actor/", "/algorithm/critic/", "/algorithm/log_alpha"],
    "tdmpc2": ["/model/_encoder.", "/model/_q.", "/model/_pi."],
}


def _torchrun(*args: str, cwd: Path, timeout: int = 240) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_MODE": "offline"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", *args]
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"{out.stdout[-3000:]}\n{out.stderr[-5000:]}"
    return out


def _run_folders(runs_root: Path, task: str, runner: str) -> list[Path]:
    return sorted((runs_root / task / runner).iterdir())


def _differences(a, b, path: str = "") -> list[str]:
    """Paths at which two checkpoints differ (tensors compared bit for bit)."""
    if isinstance(a, dict):
        keys = set(a) | set(b)
        return [d for k in sorted(keys, key=str) if k not in PER_RANK_STATE
                for d in _differences(a.get(k), b.get(k), f"{path}/{k}")]
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return [path]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _differences(x, y, f"{path}/{i}")]
    if isinstance(a, torch.Tensor):
        return [] if isinstance(b, torch.Tensor) and torch.equal(a, b) else [path]
    return [] if a == b else [path]


# ---------------------------------------------------------------------- the command line
def test_cli_ppo_rank0_alone_writes(tmp_path):
    runs = tmp_path / "runs"
    out = _torchrun(
        "-m", "locomimic.cli.train", "task=Cartpole", "device=cpu", "iterations=2", "env.num_envs=4",
        "agent.num_steps_per_env=8", f"runs_root={runs}", "logger=none",
        cwd=tmp_path,
    )
    (run,) = _run_folders(runs, "Cartpole", "ppo")  # one folder: rank 1 made none
    assert (run / "model_2.pt").is_file() and (run / "policy.onnx").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]  # nothing else written anywhere
    assert out.stdout.count("it     2/2") == 1  # only rank 0 prints progress
    assert "x 2 ranks" in out.stdout


# ---------------------------------------------------------------------- every runner, through ``train``
@pytest.fixture(scope="module")
def launch(tmp_path_factory) -> Path:
    """One torchrun launch of :func:`_worker`; returns its output folder."""
    out = tmp_path_factory.mktemp("distributed")
    _torchrun(str(Path(__file__).resolve()), str(out), cwd=out)
    return out


def _saved(out: Path, agent: str, rank: int) -> dict:
    return torch.load(out / f"{agent}_rank{rank}.pt", weights_only=False)


@pytest.mark.parametrize("agent", list(AGENTS))
def test_learners_identical_across_ranks_after_updates(launch, agent):
    r0, r1 = _saved(launch, agent, 0), _saved(launch, agent, 1)
    assert _differences(r0["before"], r1["before"]), "each rank should build its own (seeded) learner"
    stepped = _differences(r0["before"], r0["after"])
    for prefix in TRAINED[agent]:
        assert any(path.startswith(prefix) for path in stepped), f"learn took no gradient step on {prefix}"
    clock = "/elapsed_s"  # each rank's own wall-clock, not a learned value
    assert [d for d in _differences(r0["after"], r1["after"]) if d != clock] == []


@pytest.mark.parametrize("agent", list(AGENTS))
def test_seeds_differ_per_rank(launch, agent):
    r0, r1 = _saved(launch, agent, 0), _saved(launch, agent, 1)
    assert r0["reset_obs"].shape == r1["reset_obs"].shape
    assert not torch.equal(r0["reset_obs"], r1["reset_obs"])


@pytest.mark.parametrize("agent", list(AGENTS))
def test_rank0_alone_writes_run_folder(launch, agent):
    (run,) = _run_folders(launch / "runs", "Cartpole", agent)
    assert any(run.glob("model_*.pt")) and (run / "policy.onnx").is_file()
    assert _saved(launch, agent, 0)["run_dir"] == str(run)
    assert _saved(launch, agent, 1)["run_dir"] is None
    assert list((launch / "cwd_rank1").iterdir()) == []


def _worker(out: Path) -> None:
    """Runs under torchrun: trains each agent through ``train`` and saves this rank's learner around ``learn``."""
    from hydra import compose, initialize_config_dir

    import locomimic.cli.runners as runners
    from locomimic.cli.train import train
    from locomimic.conf import CONF_DIR
    from locomimic.rl import distributed

    distributed.init("cpu")  # one group for all three runs (``train`` joins it and leaves it open)
    rank = distributed.rank()
    cwd = out / f"cwd_rank{rank}"
    cwd.mkdir()
    os.chdir(cwd)  # anything a rank writes outside runs_root would land here
    build_runner = runners.build_runner
    for agent, overrides in AGENTS.items():
        saved: dict = {}

        def recording_build_runner(env, *args, **kwargs):
            saved["reset_obs"] = env.reset()[0]["policy"].clone()
            runner = build_runner(env, *args, **kwargs)
            runner.save(cwd.parent / f"{agent}_before{rank}.pt")
            runner_learn = runner.learn

            def learn(num_iterations, deadline=None):
                runner_learn(num_iterations, deadline=deadline)
                runner.save(cwd.parent / f"{agent}_after{rank}.pt")

            runner.learn = learn
            return runner

        runners.build_runner = recording_build_runner
        args = [f"runs_root={out / 'runs'}", "device=cpu", "logger=none", "env.num_envs=4", f"agent={agent}",
                *overrides]
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            cfg = compose(config_name="train", overrides=args)
        run_dir = train(cfg, args, agent)
        for phase in ("before", "after"):
            path = out / f"{agent}_{phase}{rank}.pt"
            saved[phase] = torch.load(path, weights_only=False)
            path.unlink()
        saved["run_dir"] = str(run_dir) if run_dir is not None else None
        torch.save(saved, out / f"{agent}_rank{rank}.pt")
    runners.build_runner = build_runner
    torch.distributed.destroy_process_group()


if __name__ == "__main__":
    _worker(Path(sys.argv[1]))
