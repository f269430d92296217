"""The docs run as written: the tutorial's package installs, lists and trains; every README "Everyday
commands" row runs (tiny sizes appended) and leaves what it names; the README tests what CI tests."""

from __future__ import annotations

import ctypes.util
import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest
import yaml

from test_bench import SMALL_SAC, SMALL_TDMPC2
from test_motion_fetch import write_clip_csv

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
TUTORIAL = REPO / "docs" / "tutorial.md"
EXAMPLE = REPO / "docs" / "examples" / "my_tasks"
BIN = Path(sys.executable).parent  # the test environment's commands: pip, locomimic-*
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.M | re.S)
RUN_NAME = re.compile(r"\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d-[0-9a-f]{8}")


def code_blocks(path: Path, section: str | None = None) -> list[tuple[str, str]]:
    """``(language, text)`` of the fenced blocks of a markdown file, or of one ``## section`` of it."""
    text = path.read_text()
    if section is not None:
        text = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return FENCE.findall(text)


def tutorial_package() -> dict[str, str]:
    """``{path in my_tasks/: text}``: the tutorial's blocks that start with ``# my_tasks/<path>``, in order."""
    parts: dict[str, list[str]] = {}
    for _, block in code_blocks(TUTORIAL):
        first, _, rest = block.partition("\n")
        if m := re.fullmatch(r"# my_tasks/(\S+)", first):
            parts.setdefault(m.group(1), []).append(rest.strip("\n") + "\n")
    return {path: ("\n\n" if path.endswith(".py") else "\n").join(texts) for path, texts in parts.items()}


def shell(command: str, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    """``command`` through bash in ``cwd``, with this test environment's commands first on PATH."""
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", "PIP_NO_INDEX": "1",
           "PIP_DISABLE_PIP_VERSION_CHECK": "1", "WANDB_MODE": "offline"}
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)  # as in a script or CI: a command that prompts fails


def ok(result: subprocess.CompletedProcess) -> str:
    """The command's stdout, after checking that it exited with 0 and printed no CUDA-driver warning."""
    assert result.returncode == 0, f"{result.args[-1]!r} exited {result.returncode}:\n{result.stdout[-3000:]}\n" \
                                   f"{result.stderr[-3000:]}"
    assert "Could not find or load the NVIDIA CUDA driver" not in result.stderr
    return result.stdout


def runs_of(root: Path) -> set[Path]:
    return {p for p in root.glob("*/*/*") if p.is_dir() and RUN_NAME.fullmatch(p.name)}


def strip_comment(line: str) -> str:
    return re.sub(r"\s+#.*$", "", line).strip()


# ---------------------------------------------------------------------- the tutorial
def test_the_example_package_is_the_tutorial_s_code():
    files = tutorial_package()
    assert set(files) == {"pyproject.toml", "my_tasks/__init__.py"}
    on_disk = {p.relative_to(EXAMPLE).as_posix() for p in EXAMPLE.rglob("*")
               if p.is_file() and "__pycache__" not in p.parts and ".egg-info" not in str(p)}
    assert on_disk == set(files)
    for path, text in files.items():
        assert (EXAMPLE / path).read_text() == text, f"docs/examples/my_tasks/{path} differs from docs/tutorial.md"
    compile(files["my_tasks/__init__.py"], "my_tasks/__init__.py", "exec")
    for name in ("[build-system]", "[project]", '[project.entry-points."locomimic.tasks"]'):
        assert name in files["pyproject.toml"]


def test_the_tutorial_s_uninstall_asks_no_question():
    """``pip uninstall`` without ``-y`` prompts "Proceed (Y/n)?" and fails with no terminal to answer it."""
    (block,) = [b for lang, b in code_blocks(TUTORIAL, "5. Use it") if lang == "bash"]
    (uninstall,) = [strip_comment(line) for line in block.splitlines() if line.startswith("pip uninstall")]
    assert shlex.split(uninstall)[2:] in (["-y", "my-tasks"], ["my-tasks", "-y"], ["--yes", "my-tasks"])


@pytest.mark.slow
def test_tutorial_package_installs_lists_trains_and_uninstalls(tmp_path):
    """The tutorial's files and its "Use it" commands, as written (pip offline, ``iterations=3`` appended)."""
    for path, text in tutorial_package().items():
        (tmp_path / "my_tasks" / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "my_tasks" / path).write_text(text)
    description = re.search(r'description="([^"]+)"', tutorial_package()["my_tasks/__init__.py"]).group(1)
    (block,) = [b for lang, b in code_blocks(TUTORIAL, "5. Use it") if lang == "bash"]
    install, tasks, train, uninstall = [strip_comment(line) for line in block.splitlines() if line.strip()]
    assert install.startswith("pip install") and uninstall.startswith("pip uninstall")

    def installed() -> bool:
        return shell("pip show my-tasks", tmp_path).returncode == 0

    assert not installed(), "my-tasks is installed already: pip uninstall my-tasks first"
    try:
        ok(shell(f"{install} --no-deps --no-build-isolation", tmp_path))
        assert installed()
        listed = [line for line in ok(shell(tasks, tmp_path)).splitlines() if line.startswith("Pendulum-Hold ")]
        assert len(listed) == 1 and description in listed[0]
        ok(shell(f"{train} iterations=3", tmp_path))
        (run,) = runs_of(tmp_path / "runs")
        assert run.parent == tmp_path / "runs" / "Pendulum-Hold" / "ppo"
        assert (run / "model_3.pt").is_file() and (run / "policy.onnx").is_file()
        rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
        assert [r["iteration"] for r in rows] == [1, 2, 3]
        env_cfg = yaml.safe_load((run / "env_config.yaml").read_text())
        assert env_cfg["episode_length_s"] == 4.0 and env_cfg["decimation"] == 2  # the tutorial's, not the defaults
        ok(shell(uninstall, tmp_path))  # as written: it must not wait for an answer
        assert not installed()
    finally:
        if installed():
            shell("pip uninstall -y my-tasks", tmp_path)


# ---------------------------------------------------------------------- the README
def readme_rows() -> list[str]:
    """The command column of the README's "Everyday commands" table."""
    section = README.read_text().split("\n## Everyday commands\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^\| `([^`]+)` \|", section, re.M)


TRAIN_ROW = "locomimic-train task=NAME agent=ppo env.num_envs=N iterations=K"
VALUES = {"NAME": "Cartpole", "N": "8", "K": "2", "FILE": "bench.json"}


def expand(row: str, run: Path | None = None) -> dict[str, str]:
    """``{choice: shell command}`` a row stands for: placeholders filled, ``...`` the train row's
    arguments, ``[optional]`` parts kept, ``{a,b}`` one command per choice (``""`` when there is none)."""
    values = {**VALUES, "RUN": str(run)}
    train_args = TRAIN_ROW.split(" ", 1)[1]
    command = re.sub(r"\[([^\]]+)\]", r"\1", row.replace("...", train_args))
    command = re.sub(r"\b(NAME|N|K|RUN|FILE)\b", lambda m: values[m.group(1)], command)
    braces = re.search(r"\{([^}]+)\}", command)
    if braces is None:
        return {"": command}
    return {choice: command[:braces.start()] + choice + command[braces.end():] for choice in braces.group(1).split(",")}


@dataclass
class Workspace:
    """The folder the README's commands run in, and the run the train row made there."""

    root: Path
    run: Path | None = None
    log: list[str] = field(default_factory=list)

    @property
    def runs(self) -> Path:
        return self.root / "runs"


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Workspace:
    ws = Workspace(tmp_path_factory.mktemp("readme"))
    (command,) = expand(TRAIN_ROW).values()
    ws.log.append(ok(shell(command, ws.root)))
    (ws.run,) = runs_of(ws.runs)
    return ws


def check_tasks(ws: Workspace, commands: dict[str, str]) -> None:
    out = ok(shell(commands[""], ws.root))
    for name in ("Cartpole", "PassiveWalker", "Tracking-Flat-G1"):
        assert any(line.startswith(f"{name} ") for line in out.splitlines()), name


def check_train(ws: Workspace, commands: dict[str, str]) -> None:
    assert ws.run.parent == ws.runs / "Cartpole" / "ppo"  # runs/<task>/<agent>/<time>-<config hash>/
    for name in ("config.yaml", "env_config.yaml", "metrics.jsonl", "model_2.pt", "policy.onnx"):
        assert (ws.run / name).is_file(), name
    assert f"run {ws.run.relative_to(ws.root)}" in ws.log[0]


def check_resume(ws: Workspace, commands: dict[str, str]) -> None:
    before = runs_of(ws.runs)
    ok(shell(commands[""], ws.root))
    assert runs_of(ws.runs) == before and (ws.run / "model_4.pt").is_file()  # the same run, two iterations on


def check_time_limit(ws: Workspace, commands: dict[str, str]) -> None:
    before = runs_of(ws.runs)
    out = ok(shell(f"{commands['']} iterations=1000000 time_limit_min=0.02", ws.root))
    (run,) = runs_of(ws.runs) - before
    assert "time limit of 0.02 min reached at iteration" in out
    assert run.name[-8:] == ws.run.name[-8:]  # the same training asked for: the same hash
    assert list(run.glob("model_*.pt")) and (run / "policy.onnx").is_file()


def check_capture_step(ws: Workspace, commands: dict[str, str]) -> None:
    before = runs_of(ws.runs)
    ok(shell(commands[""], ws.root))
    (run,) = runs_of(ws.runs) - before
    assert yaml.safe_load((run / "env_config.yaml").read_text())["capture_step"] is True
    assert (run / "model_2.pt").is_file()


def check_multirun(ws: Workspace, commands: dict[str, str]) -> None:
    before = runs_of(ws.runs)
    out = ok(shell(commands[""], ws.root))
    new = runs_of(ws.runs) - before
    seeds = sorted(yaml.safe_load((run / "config.yaml").read_text())["seed"] for run in new)
    assert seeds == [1, 2] and all(run.parent == ws.runs / "Cartpole" / "ppo" for run in new)
    jobs = [line for line in out.splitlines() if line.startswith("[hydra] ")]
    assert any("#0 : " in line and "seed=1" in line for line in jobs), jobs
    assert any("#1 : " in line and "seed=2" in line for line in jobs), jobs
    (sweep,) = (ws.runs / "multirun").glob("*/multirun.yaml")
    assert [p.name for p in sweep.parent.iterdir()] == ["multirun.yaml"]
    assert not (ws.root / "multirun").exists()


def check_play(ws: Workspace, commands: dict[str, str]) -> None:
    from locomimic.utils.gl import gl_backend

    command = commands[""]
    try:
        gl_backend()
    except RuntimeError:  # no OpenGL here: the rollout without its video
        command = command.replace(" video=out.mp4", "")
    out = ok(shell(f"{command} steps=20 num_envs=2", ws.root))
    assert any(line.startswith("episodes ") for line in out.splitlines()), out  # the table, not a dict
    if "video=" in command:
        assert (ws.root / "out.mp4").stat().st_size > 1000


def check_export(ws: Workspace, commands: dict[str, str]) -> None:
    (ws.run / "policy.onnx").unlink()
    ok(shell(commands[""], ws.root))
    assert (ws.run / "policy.onnx").stat().st_size > 0


BENCH_SIZES = {"sim": [], "env": [], "ppo": [], "sac": SMALL_SAC, "tdmpc2": SMALL_TDMPC2}


def check_bench(ws: Workspace, commands: dict[str, str]) -> None:
    assert set(commands) == set(BENCH_SIZES)
    for bench, command in commands.items():
        (ws.root / "bench.json").unlink(missing_ok=True)
        sizes = shlex.join(["--steps", "2", "--repeats", "1", *BENCH_SIZES[bench]])
        ok(shell(f"{command} {sizes}", ws.root))
        assert json.loads((ws.root / "bench.json").read_text())["bench"] == bench


def check_motion(ws: Workspace, commands: dict[str, str]) -> None:
    from locomimic.utils.gl import gl_backend

    www = ws.root / "www"
    write_clip_csv(www / "g1" / "walk1_subject1.csv")
    write_clip_csv(ws.root / "clip.csv")
    arguments = {  # in the order they depend on each other
        "synth": "walk -o walk.npz --duration 3", "info": "walk.npz", "render": "walk.npz -o walk.mp4",
        "convert": "clip.csv -o clip.npz", "fetch": f"lafan1 walk1_subject1 --cache cache --url file://{www}",
    }
    assert set(commands) == set(arguments)
    try:
        gl_backend()
    except RuntimeError:
        del arguments["render"]
    outputs = {name: ok(shell(f"{commands[name]} {args}", ws.root)) for name, args in arguments.items()}
    assert "frames:   151" in outputs["info"]  # 3 s at 50 fps
    assert (ws.root / "clip.npz").is_file() and (ws.root / "cache" / "walk1_subject1_50fps.npz").is_file()
    if "render" in arguments:
        assert (ws.root / "walk.mp4").stat().st_size > 1000


def check_deploy(ws: Workspace, commands: dict[str, str]) -> None:
    ok(shell(f"{commands['']} --output sim2sim.json", ws.root))
    report = json.loads((ws.root / "sim2sim.json").read_text())
    assert report["decimation"] == 2 and report["episode_steps"] > 0


def check_eval(ws: Workspace, commands: dict[str, str]) -> None:
    ok(shell(f"{commands['']} num_envs=2", ws.root))
    result = json.loads((ws.run / "eval.json").read_text())
    latest = max(ws.run.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    assert Path(result["checkpoint"]) == latest and result["num_envs"] == 2


def check_pipeline(ws: Workspace, commands: dict[str, str]) -> None:
    sizes = ["--quick", "--set", "ppo.iterations=1", "bc.hidden_dims=[16,16]", "ppo.hidden_dims=[16,16]",
             "demos.steps=30", "episode_length_s=0.2"]
    ok(shell(f"{commands['']} {shlex.join(sizes)}", ws.root))
    (run,) = (ws.runs / "PassiveWalker" / "pipeline").iterdir()
    assert RUN_NAME.fullmatch(run.name)
    for name in ("summary.json", "bc_table.md", "ppo_table.md", "final_eval.md", "policy.onnx"):
        assert (run / name).is_file(), name
    assert "scratch" in (run / "ppo_table.md").read_text()  # --compare


ROWS: dict[str, Callable[[Workspace, dict[str, str]], None]] = {
    "locomimic-tasks": check_tasks,
    TRAIN_ROW: check_train,
    "locomimic-train ... resume=true": check_resume,
    "locomimic-train ... time_limit_min=8": check_time_limit,
    "locomimic-train ... +env.capture_step=true": check_capture_step,
    "locomimic-train -m ... seed=1,2": check_multirun,
    "locomimic-play run_dir=RUN [video=out.mp4]": check_play,
    "locomimic-export run_dir=RUN": check_export,
    "locomimic-deploy sim2sim RUN/policy.onnx [--seconds 10]": check_deploy,
    "locomimic-bench {sim,env,ppo,sac,tdmpc2} --task NAME --num-envs N [--json FILE]": check_bench,
    "locomimic-motion {convert,fetch,synth,render,info}": check_motion,
    "locomimic-eval run_dir=RUN": check_eval,
    "locomimic-pipeline passive_walker [--compare]": check_pipeline,
}


def test_every_readme_row_has_a_check():
    assert readme_rows() == list(ROWS)


@pytest.mark.slow
@pytest.mark.parametrize("row", list(ROWS), ids=[check.__name__[len("check_"):] for check in ROWS.values()])
def test_readme_row_runs_and_leaves_what_it_names(workspace, row):
    ROWS[row](workspace, expand(row, workspace.run))


def test_no_cuda_driver_warning_where_the_cpu_is_the_only_device():
    """docs/getting_started.md: the warning is dropped on a machine without CUDA; the verbose switch shows it."""
    import torch

    if torch.cuda.is_available():
        pytest.skip("a CUDA machine: warp finds its driver and prints no such warning")
    command = [sys.executable, "-c", "import locomimic.sim.simulation, warp; warp.init(); print(warp.get_cuda_device_count())"]
    quiet = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert quiet.returncode == 0 and quiet.stdout.split()[-1] == "0"
    assert "CUDA driver" not in quiet.stderr
    verbose = subprocess.run(command, capture_output=True, text=True, timeout=300,
                             env={**os.environ, "LOCOMIMIC_WARP_VERBOSE": "1"})
    assert verbose.returncode == 0
    if ctypes.util.find_library("cuda") is None:  # no driver installed at all: warp's line, shown on request
        assert "Could not find or load the NVIDIA CUDA driver" in verbose.stderr


def test_readme_tests_what_ci_tests():
    """The README's test command is the one ``.ci/run`` runs (so CI runs the slow tests too)."""
    (block,) = [b for lang, b in code_blocks(README, "Run the tests") if lang == "bash"]
    readme_pytest = block.strip().split("&&")[-1].strip()
    ci = [line.strip() for line in (REPO / ".ci" / "run").read_text().splitlines() if "pytest" in line
          and not line.lstrip().startswith("#")]
    assert ci == [readme_pytest]
