"""Reliability probes of eval, export, play, bench and tasks, and of how fast every command refuses bad input.

A bad setting must be answered before the heavy imports (torch, the simulator): these tests check that
torch is not imported when the error is printed, which holds on any machine, where a timing would not
(the wall-clock figures are in docs/reliability.md, from ``benchmarks/time_to_error.sh``).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_cli import run_train
from tests.test_cli_errors import run_command

PROBE = """
import sys
sys.argv = {argv!r}
from locomimic.cli import {module} as cli
try:
    cli.main()
except SystemExit as e:
    print("exit", e.code)
print("torch imported" if "torch" in sys.modules else "torch not imported")
"""


def _probe(module: str, *argv: str, cwd: Path) -> tuple[str, str]:
    code = PROBE.format(argv=[f"locomimic-{module}", *argv], module=module)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=cwd)
    return out.stdout, out.stderr


@pytest.mark.parametrize(("module", "argv", "message"), [
    ("train", ["iterations=abc"], "iterations='abc': expected a positive integer"),
    ("train", ["task=NoSuchTask"], "unknown task 'NoSuchTask'"),
    ("train", ["env.num_envs=0"], "env.num_envs=0: expected a positive integer"),
    ("train", ["device=gpu"], "device='gpu': expected auto, cpu, cuda or cuda:<index>"),
    ("train", ["time_limit_min=nan"], "time_limit_min=nan: expected a positive number of minutes"),
    ("train", ["torch_threads=0"], "torch_threads=0: expected auto, all or a positive number of threads"),
    ("train", ["runs_root=/proc/locomimic"], "runs_root='/proc/locomimic': cannot"),
    ("train", ["resume=true"], "resume=true: no run of Cartpole/ppo"),
    ("eval", ["run_dir=nowhere"], "run_dir='nowhere': no config.yaml"),
    ("play", ["run_dir=nowhere"], "run_dir='nowhere': no config.yaml"),
    ("export", ["run_dir=nowhere"], "run_dir='nowhere': no config.yaml"),
])
def test_bad_settings_are_refused_before_torch_is_imported(tmp_path, module, argv, message):
    stdout, stderr = _probe(module, *argv, cwd=tmp_path)
    assert "exit 2" in stdout, stderr
    assert message in stderr and "Traceback" not in stderr
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert "torch not imported" in stdout
    assert not any(tmp_path.iterdir())  # no runs/ folder, nothing written


def test_locomimic_tasks_lists_without_torch(tmp_path):
    stdout, stderr = _probe("tasks", cwd=tmp_path)
    assert "Tracking-Flat-G1" in stdout and "Cartpole" in stdout, stderr
    assert "torch not imported" in stdout


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    return run_train(tmp_path_factory.mktemp("runs"), "iterations=1", "env.num_envs=2", "agent.num_steps_per_env=2")


def test_eval_and_export_check_their_output_before_the_work(run, tmp_path, monkeypatch, capsys):
    from locomimic.cli import eval as eval_cli
    from locomimic.cli import export, runners

    def built(*args, **kwargs):
        raise AssertionError("the env was built before the output path was checked")

    monkeypatch.setattr(runners, "load_run", built)
    a_file = tmp_path / "taken"
    a_file.write_text("")
    for module, prog in ((eval_cli, "eval"), (export, "export")):
        assert run_command(module, [f"run_dir={run}", f"output={a_file}/out.json", "device=cpu"], monkeypatch) == 2
        assert capsys.readouterr().err == (f"locomimic-{prog}: error: output='{a_file}/out.json': "
                                           f"'{a_file}' is a file, expected a folder\n")
        assert run_command(module, [f"run_dir={run}", f"output={tmp_path}", "device=cpu"], monkeypatch) == 2
        assert "is a folder, expected a file" in capsys.readouterr().err
    assert a_file.read_text() == ""


def test_eval_writes_its_report_whole(run, tmp_path, monkeypatch, capsys):
    from locomimic.cli import eval as eval_cli

    out = tmp_path / "deep" / "eval.json"
    monkeypatch.setattr(sys, "argv", ["locomimic-eval", f"run_dir={run}", f"output={out}", "num_envs=2", "device=cpu"])
    eval_cli.main()
    report = json.loads(out.read_text())
    assert report["task"] == "Cartpole" and report["num_envs"] == 2
    assert [p.name for p in out.parent.iterdir()] == ["eval.json"]  # no temporary file beside it


def test_bench_checks_its_json_path_first(tmp_path, capsys):
    from locomimic.cli import bench

    a_file = tmp_path / "taken"
    a_file.write_text("")
    with pytest.raises(SystemExit) as e:
        bench.main(["sim", "--task", "Cartpole", "--num-envs", "2", "--device", "cpu", "--json", f"{a_file}/b.json"])
    assert e.value.code == 2
    assert capsys.readouterr().err == (f"locomimic-bench: error: --json='{a_file}/b.json': '{a_file}' is a file, "
                                       f"expected a folder\n")
    with pytest.raises(SystemExit) as e:
        bench.main(["sim", "--task", "Cartpole", "--num-envs", "2", "--device", "cpu", "--torch-threads", "none"])
    assert e.value.code == 2
    assert "--torch-threads='none': expected auto, all or a positive number of threads" in capsys.readouterr().err


def test_a_crash_exits_1_a_bad_command_line_2(tmp_path, monkeypatch, capsys):
    """Scripts tell a refused input (2) from a crash of a command that started (1, Hydra's)."""
    from locomimic.cli import train as train_cli

    def crash(*args, **kwargs):
        raise RuntimeError("a bug in the command")

    monkeypatch.setattr(train_cli, "train", crash)
    assert run_command(train_cli, [f"runs_root={tmp_path}"], monkeypatch) == 1
    assert run_command(train_cli, ["itertions=3", f"runs_root={tmp_path}"], monkeypatch) == 2


def test_a_task_config_imports_no_simulator():
    """A deep ``+env.`` key is checked against the task's config: building every shipped task's config imports
    torch (its terms) but not warp, mujoco_warp, tensordict or rsl-rl, which only an env needs."""
    code = ("import sys, locomimic\n"
            "for name in locomimic.list_tasks():\n"
            "    locomimic.get_task(name).env_cfg()\n"
            "print(sorted(m for m in ('warp', 'mujoco_warp', 'tensordict', 'rsl_rl') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
