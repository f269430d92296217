"""The guides run as written: docs/robots.md's package (a second humanoid, from its MJCF to a deployed
tracking policy) and the third-party agent at the end of docs/agents.md are built from their code
blocks, installed, trained two iterations and exported."""

from __future__ import annotations

import importlib
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from locomimic import registry
from test_docs import REPO, code_blocks, ok, runs_of, shell

ROBOTS = REPO / "docs" / "robots.md"
AGENTS = REPO / "docs" / "agents.md"
DEPLOY = REPO / "docs" / "deploy.md"


def package_files(path: Path, project: str, section: str | None = None) -> dict[str, str]:
    """``{path in project/: text}``: the blocks of a page that start with ``# <project>/<path>``, in order."""
    parts: dict[str, list[str]] = {}
    for _, block in code_blocks(path, section):
        first, _, rest = block.partition("\n")
        if m := re.fullmatch(rf"# {re.escape(project)}/(\S+)", first):
            parts.setdefault(m.group(1), []).append(rest.strip("\n") + "\n")
    return {p: ("\n\n" if p.endswith(".py") else "\n").join(texts) for p, texts in parts.items()}


def write_package(root: Path, project: str, files: dict[str, str]) -> Path:
    for path, text in files.items():
        (root / project / path).parent.mkdir(parents=True, exist_ok=True)
        (root / project / path).write_text(text)
    return root / project


def bash_block(path: Path, section: str) -> str:
    (block,) = [b for lang, b in code_blocks(path, section) if lang == "bash"]
    return block


def offline(script: str, project: str) -> str:
    """The page's ``pip install -e <project>`` without the index and the build isolation it would download."""
    line = f"pip install -e {project}"
    assert line in script, f"expected {line!r} in the page's commands"
    return script.replace(line, f"{line} --no-deps --no-build-isolation", 1)


def run_script(script: str, cwd: Path) -> str:
    return ok(shell(f"set -euo pipefail\n{script}", cwd))


def installed(distribution: str, cwd: Path) -> bool:
    return shell(f"pip show {distribution}", cwd).returncode == 0


@pytest.fixture(scope="module")
def biped(tmp_path_factory):
    """docs/robots.md's modules, imported here (its task registered only while this module's tests run)."""
    root = write_package(tmp_path_factory.mktemp("robots"), "my-robots", package_files(ROBOTS, "my-robots"))
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(root))
        mp.setattr(registry, "_TASKS", dict(registry._TASKS))
        registry.list_tasks()  # the installed task packages first, then the guide's
        modules = {name: importlib.import_module(f"my_robots.{name}") for name in ("biped", "gait", "tracking")}
        yield modules
        for name in [m for m in sys.modules if m == "my_robots" or m.startswith("my_robots.")]:
            del sys.modules[name]


@pytest.fixture(scope="module")
def gait_file(biped, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("clip") / "biped_walk.npz"
    from locomimic.motions import save_npz

    save_npz(biped["gait"].gait_clip(), path)
    return path


def biped_env_cfg(biped, motion_file: Path, num_envs: int = 2):
    cfg = biped["tracking"].biped_tracking_cfg()
    cfg.motion_file, cfg.scene.num_envs = str(motion_file), num_envs
    return cfg


# ---------------------------------------------------------------------- docs/robots.md
def test_robots_guide_is_a_whole_package():
    files = package_files(ROBOTS, "my-robots")
    assert set(files) == {"pyproject.toml", "my_robots/__init__.py", "my_robots/biped.py", "my_robots/gait.py",
                          "my_robots/tracking.py"}
    for path, text in files.items():
        if path.endswith(".py"):
            compile(text, path, "exec")
    assert '[project.entry-points."locomimic.tasks"]' in files["pyproject.toml"]


def test_biped_names_gains_and_standing_height_are_the_model_s(biped):
    import mujoco

    from locomimic.deploy.motion_layout import model_names
    from locomimic.scene.entity import add_pd_actuators

    b, t = biped["biped"], biped["tracking"]
    joints, bodies, root = model_names(b.biped_model())
    assert list(b.JOINT_NAMES) == joints and list(b.BODY_NAMES) == bodies and root == "pelvis"
    spec = b.biped_spec()
    assert add_pd_actuators(spec, b.ACTUATORS) == joints  # every joint driven once, in model order
    model = spec.compile()
    w, zeta = 2 * np.pi * 10.0, 2.0
    for a in range(model.nu):
        armature = model.dof_armature[model.jnt_dofadr[model.actuator_trnid[a, 0]]]
        assert model.actuator_gainprm[a, 0] == pytest.approx(armature * w**2)
        assert -model.actuator_biasprm[a, 2] == pytest.approx(2 * zeta * armature * w)
        assert model.actuator_gainprm[a, 0] * b.ACTION_SCALE[next(e for e in b.MOTORS if re.fullmatch(
            e, model.actuator(a).name))] == pytest.approx(0.25 * model.actuator_forcerange[a, 1])
    data = mujoco.MjData(model)
    data.qpos[:] = b.default_qpos(model)
    data.qpos[2] = b.BIPED.init_state.pos[2]
    mujoco.mj_kinematics(model, data)
    soles = [data.site(n).xpos[2] for n in b.SOLE_SITE_NAMES]
    assert soles == pytest.approx([0.002, 0.002], abs=1e-9)  # the initial state stands 2 mm above the ground
    assert (t.POLICY_DIM, t.CRITIC_DIM) == (80, 170)  # the widths the guide gives


def test_the_gait_clip_walks_on_planted_feet_and_passes_the_check(biped, gait_file):
    from locomimic.motions import load_npz

    b = biped["biped"]
    assert "agrees" in biped["gait"].check_clip(str(gait_file))
    clip = load_npz(gait_file)
    assert clip.num_frames == 201 and clip.fps == 50  # the guide's "201 frames at 50 fps"
    default = [b.DEFAULT_JOINT_POS[n] for n in clip.joint_names]
    assert clip.joint_pos[0] == pytest.approx(default, abs=1e-6)  # it starts in the standing pose
    feet = [clip.body_names.index(n) for n in ("left_foot", "right_foot")]
    foot_pos = clip.body_pos_w[:, feet]  # [T, 2, 3]
    lower = foot_pos[:, :, 2].argmin(axis=1)
    frames = np.arange(1, clip.num_frames)
    slide = np.linalg.norm(foot_pos[frames, lower[1:], :2] - foot_pos[frames - 1, lower[1:], :2], axis=-1)
    assert slide.max() < 1e-5  # the stance foot stays where it is
    assert foot_pos[:, :, 2].min() > 0.0 and clip.body_pos_w[-1, 0, 0] > 1.0  # above the ground, and forwards


def test_the_tracking_task_checks_the_clip_against_the_biped(biped, gait_file, tmp_path):
    """The motion command checks a clip of a robot that is neither the G1 nor MyoFullBody against its own
    robot: the guide's clip loads; the same file with two joint names swapped stops at start-up."""
    import locomimic
    from locomimic.motions import MotionFormatError, load_npz, save_npz

    env = locomimic.make("Tracking-Flat-Biped", cfg=biped_env_cfg(biped, gait_file))
    assert env.command_manager.get_term("motion").motion.joint_names == list(biped["biped"].JOINT_NAMES)
    clip = load_npz(gait_file)
    names = list(clip.joint_names)
    names[1], names[2] = names[2], names[1]  # hip pitch <-> knee, their columns left in place
    clip.joint_names = names
    swapped = save_npz(clip, tmp_path / "swapped.npz")
    with pytest.raises(MotionFormatError, match=r"forward kinematics .* body '\w+' is [\d.]+ m from where"):
        locomimic.make("Tracking-Flat-Biped", cfg=biped_env_cfg(biped, swapped))


G1_LEFT_BEHIND = {  # a row of the guide's table with its G1 value: (edit, what the start-up error names)
    "foot_friction": (lambda c: c.events["foot_friction"].params.update(names=(r".*_foot\d_collision",)),
                      "left_foot_collision"),
    "torso_com": (lambda c: c.events["torso_com"].params.update(names=("torso_link",)), "'torso'"),
    "imu_site": (lambda c: c.observations["policy"].terms["base_lin_vel"].params.update(site_name="imu_in_pelvis"),
                 "'imu'"),
    "anchor": (lambda c: setattr(c.commands["motion"], "anchor_body_name", "torso_link"), "'torso'"),
    "end_effectors": (lambda c: c.terminations["ee_body_pos"].params.update(body_names=("left_ankle_roll_link",)),
                      "'left_foot'"),
    "widths": (lambda c: c.events["check_observation_dims"].params.update(expected={"policy": 160, "critic": 286}),
               "has 80 dims, expected 160"),
}


@pytest.mark.parametrize("row", list(G1_LEFT_BEHIND))
def test_a_g1_value_left_behind_stops_at_start_up_naming_the_robot_s(biped, gait_file, row):
    import locomimic

    edit, named = G1_LEFT_BEHIND[row]
    cfg = biped_env_cfg(biped, gait_file)
    edit(cfg)
    with pytest.raises(ValueError) as e:
        locomimic.make("Tracking-Flat-Biped", cfg=cfg).reset()
    assert named in str(e.value)


def metadata_table_keys() -> list[str]:
    """The metadata keys of docs/robots.md's "What the export carries" table."""
    section = ROBOTS.read_text().split("\n## 8. What the export carries\n", 1)[1].split("\n## ", 1)[0]
    return [k for cell in re.findall(r"^\| (`[^|]+`) \|", section, re.M) for k in re.findall(r"`(\w+)`", cell)]


def deploy_required_keys() -> set[str]:
    """The keys docs/deploy.md marks as required by sim2sim (``yes``, ``tracking``)."""
    section = DEPLOY.read_text().split("\n## Metadata keys\n", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (.+?) \| .+ \| (yes|yes, or .+?|tracking) \|$", section, re.M)
    return {k for cell, _ in rows for k in re.findall(r"`(\w+)`", cell)} - {"robot_mjcf_file"}


@pytest.mark.slow
def test_robots_guide_installs_makes_its_clip_trains_exports_and_deploys(biped, tmp_path):
    """docs/robots.md's files and its "Use it" commands, as written (pip offline)."""
    from locomimic.export.onnx import read_metadata

    write_package(tmp_path, "my-robots", package_files(ROBOTS, "my-robots"))
    script = offline(bash_block(ROBOTS, "7. Use it"), "my-robots")
    assert not installed("my-robots", tmp_path), "my-robots is installed already: pip uninstall my-robots first"
    try:
        out = run_script(script, tmp_path)
    finally:
        if installed("my-robots", tmp_path):
            shell("pip uninstall -y my-robots", tmp_path)
    assert "wrote biped_walk.npz: 201 frames at 50 fps" in out and "forward kinematics of the biped" in out
    (run,) = runs_of(tmp_path / "runs")
    assert run.parent == tmp_path / "runs" / "Tracking-Flat-Biped" / "ppo"
    assert (run / "model_2.pt").is_file()
    assert "ended by" in out and "joint_pos" in out  # sim2sim's report, with its tracking table

    meta = read_metadata(run / "policy.onnx")
    keys = metadata_table_keys()
    assert len(keys) >= 15 and set(keys) <= set(meta), set(keys) - set(meta)
    assert deploy_required_keys() <= set(keys), "the guide's table leaves out a key sim2sim needs"
    b, t = biped["biped"], biped["tracking"]
    assert meta["joint_names"].split(",") == list(b.JOINT_NAMES)
    floats = lambda key: [float(x) for x in meta[key].split(",")]  # noqa: E731
    assert floats("default_joint_pos") == pytest.approx([b.DEFAULT_JOINT_POS[j] for j in b.JOINT_NAMES])
    assert floats("joint_effort_limit")[:8] == [50.0] * 8 and floats("joint_effort_limit")[9:] == [10.0] * 4
    assert meta["anchor_body_name"] == "torso" and meta["body_names"].split(",") == list(t.TRACKED_BODY_NAMES)
    assert sum(int(d) for d in meta["observation_dims"].split(",")) == t.POLICY_DIM
    assert json.loads(meta["observation_terms"])["base_lin_vel"] == {"func": "imu_lin_vel",
                                                                     "params": {"site_name": "imu"}}
    assert float(meta["step_dt"]) == 0.02


# ---------------------------------------------------------------------- docs/agents.md: the worked example
AGENT_SECTION = "A worked example: augmented random search from a package"


def test_agents_example_is_a_whole_package():
    files = package_files(AGENTS, "my-agents", AGENT_SECTION)
    assert set(files) == {"pyproject.toml", "my_agents/__init__.py"}
    assert files == package_files(AGENTS, "my-agents")  # no block of the package outside its section
    compile(files["my_agents/__init__.py"], "my_agents/__init__.py", "exec")
    assert '[project.entry-points."locomimic.agents"]' in files["pyproject.toml"]
    for name in ("training_iterations", "MetricLogger", "save_checkpoint", "load_checkpoint", ".resume(",
                 "export_policy", "def collect", "def update", "def act", "def learn"):
        assert name in files["my_agents/__init__.py"], name


@pytest.mark.slow
def test_agents_example_trains_resumes_exports_and_deploys(tmp_path):
    """The section's package and commands as written (pip offline): 2 iterations on Cartpole through
    ``python -m locomimic.cli.train agent=ars``, 2 more resumed, the export, sim2sim."""
    import onnxruntime as ort
    import torch
    import yaml

    write_package(tmp_path, "my-agents", package_files(AGENTS, "my-agents", AGENT_SECTION))
    script = offline(bash_block(AGENTS, AGENT_SECTION), "my-agents")
    assert not installed("my-agents", tmp_path), "my-agents is installed already: pip uninstall my-agents first"
    try:
        out = run_script(script, tmp_path)
    finally:
        if installed("my-agents", tmp_path):
            shell("pip uninstall -y my-agents", tmp_path)
    (run,) = runs_of(tmp_path / "runs")
    assert run.parent == tmp_path / "runs" / "Cartpole" / "ars"
    assert "resumed from" in out and "episode" in out  # the resume, and sim2sim's report
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["agent"] == {"num_steps": None, "step_size": 0.05, "noise_std": 0.1, "top_fraction": 0.5,
                                 "normalize_obs": False, "log_interval": 1, "save_interval": 50}
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_2.pt", "model_4.pt"]
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4]
    assert rows[2]["time_s"] > rows[1]["time_s"]  # the resumed run's clock goes on from the checkpoint's
    assert all(r["episode/count"] == 64 and r["perf/steps_per_s"] > 0 for r in rows)  # one episode per world

    state = torch.load(run / "model_4.pt", weights_only=False)
    assert state["iteration"] == 4 and state["signature"]["agent"] == "ars"
    weight = state["policy"]["1.weight"].numpy()  # [1, 4]: the linear policy, no normaliser
    obs = np.random.default_rng(0).normal(size=(16, weight.shape[1])).astype(np.float32)
    session = ort.InferenceSession(str(run / "policy.onnx"), providers=["CPUExecutionProvider"])
    (actions,) = session.run(["actions"], {"obs": obs})
    np.testing.assert_allclose(actions, obs @ weight.T, atol=1e-6)  # the export is the last checkpoint's policy
    assert session.get_modelmeta().custom_metadata_map["joint_names"] == "slider"  # the env's deployment metadata
