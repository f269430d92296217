"""``locomimic-bench``: every sub-benchmark runs on the example task and writes the figures it names."""

from __future__ import annotations

import json

import pytest

from locomimic.cli.bench import main

SMALL_SAC = ["--agent-set", "batch_size=64", "--agent-set", "actor_hidden_dims=[32]",
             "--agent-set", "critic_hidden_dims=[32]", "--agent-set", "learning_starts=2"]
SMALL_TDMPC2 = [f"--agent-set={kv}" for kv in (
    "latent_dim=16", "enc_dim=32", "mlp_dim=32", "num_bins=21", "horizon=3", "batch_size=16", "updates_per_collect=2",
    "mppi_iterations=2", "num_samples=16", "num_pi_trajs=2", "num_elites=4", "seed_iterations=3", "buffer_size=2000",
)]


@pytest.mark.parametrize(("bench", "extra", "keys"), [
    ("sim", [], {"physics_steps_per_s"}),
    ("env", [], {"env_steps_per_s", "physics_only_env_steps_per_s", "outside_physics_share", "build_s"}),
    ("ppo", [], {"collect_s", "learn_s", "iteration_s"}),
    ("sac", SMALL_SAC, {"collect_env_steps_per_s", "updates_per_s", "iteration_s"}),
    ("sac", [*SMALL_SAC, "--agent", "meansac"], {"updates_per_s"}),
    ("tdmpc2", SMALL_TDMPC2, {"plan_ms_per_env_step", "collect_env_steps_per_s", "updates_per_s"}),
])
def test_bench_writes_its_figures(tmp_path, single_thread, capsys, bench, extra, keys):
    out = tmp_path / "b.json"
    main([bench, "--task", "Cartpole", "--num-envs", "4", "--device", "cpu", "--steps", "2", "--repeats", "2",
          "--json", str(out), *extra])
    record = json.loads(out.read_text())
    assert keys <= set(record) and record["card"] and record["mujoco"]
    for key in keys:
        value = record[key]["median"] if isinstance(record[key], dict) else record[key]
        assert value >= 0
    assert f"locomimic-bench {bench}" in capsys.readouterr().out


def test_bench_rejects_an_unknown_agent_key(tmp_path):
    with pytest.raises(SystemExit) as e:
        main(["sac", "--task", "Cartpole", "--num-envs", "2", "--device", "cpu", "--agent-set", "nope=1"])
    assert e.value.code == 2


def test_bench_uses_only_public_runner_methods():
    """The benches time what any registered agent offers (``learn``, ``collect``, ``update``, ``act``), never a
    runner's internals, and build runners through the registry, importing no agent module."""
    import ast
    from pathlib import Path

    import locomimic.cli.bench as bench

    tree = ast.parse(Path(bench.__file__).read_text())
    private = [f"line {n.lineno}: runner.{n.attr}" for n in ast.walk(tree) if isinstance(n, ast.Attribute)
               and isinstance(n.value, ast.Name) and n.value.id == "runner" and n.attr.startswith("_")]
    assert not private
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any(m.startswith("locomimic.agents") for m in imported if m)
