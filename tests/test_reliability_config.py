"""Bad values are caught before the work starts (docs/reliability.md, "Bad values, caught before the work starts").

Probes through ``locomimic-train`` (its ``main()`` in this process): a bad number of the env, the sim, a term
or the agent, and a size that does not fit in memory, each exit 2 with one line naming the key, the value
and what is allowed, before the simulation (or the runner) allocates anything and with no run folder left;
good values still train. Then the pieces: the validator's rules, the memory estimate against what warp
allocates, the free-memory reading on CUDA.
"""

from __future__ import annotations

import copy
import math
import re
import sys

import pytest

import locomimic
from locomimic.cli import train as train_cli
from locomimic.registry import get_task, list_tasks
from locomimic.sim import Simulation
from locomimic.utils import memory
from locomimic.utils.config import ConfigError

BASE = ("task=Cartpole", "env.num_envs=2", "iterations=1", "device=cpu", "logger=none", "export_onnx=false",
        "agent.num_steps_per_env=4")


def train(tmp_path, monkeypatch, capsys, *overrides: str) -> tuple[int, str]:
    """``locomimic-train BASE... overrides...`` as its console script runs it: (exit status, stderr)."""
    argv = [*BASE, f"runs_root={tmp_path / 'runs'}", *overrides]
    if any(o.startswith("agent=") for o in overrides):  # SAC / TD-MPC2 have no num_steps_per_env
        argv.remove("agent.num_steps_per_env=4")
    monkeypatch.setattr(sys, "argv", ["locomimic-train", *argv])
    try:
        train_cli.main()
        code = 0
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr().err


def run_folders(tmp_path) -> list:
    return sorted((tmp_path / "runs").glob("*/*/*"))


@pytest.fixture
def no_sim(monkeypatch):
    """Building the simulation (mujoco_warp's allocation) fails the probe: each bad value must be refused
    before it (without the fix, the probe fails here at once instead of training or growing for minutes)."""
    def built(*args, **kwargs):
        raise AssertionError("the simulation was built before the bad value was refused")

    monkeypatch.setattr(Simulation, "__init__", built)


ENV_PROBES = [
    ("+env.sim.timestep=-0.01", "env.sim.timestep=-0.01: expected a positive number of seconds"),
    ("+env.sim.timestep=0", "env.sim.timestep=0: expected a positive number of seconds"),
    ("+env.decimation=0", "env.decimation=0: expected a positive integer"),
    ("+env.decimation=1.5", "env.decimation=1.5: expected a positive integer"),
    ("+env.actions.cart.scale=nan", "env.actions.cart.scale=nan: expected a finite number"),
    ("+env.rewards.alive.weight=inf", "env.rewards.alive.weight=inf: expected a finite number"),
    ("+env.sim.gravity=[0,0,nan]", "env.sim.gravity=[0, 0, nan]: expected finite numbers"),
    ("+env.sim.solver=sor", "env.sim.solver='sor': expected one of 'newton', 'cg'"),
    ("+env.sim.iterations=0", "env.sim.iterations=0: expected a positive integer"),
    ("+env.events.reset_joints.params.position_range=[0.1,-0.1]",
     "env.events.reset_joints.params.position_range=[0.1, -0.1]: expected a (low, high) pair with low <= high"),
    ("+env.observations.policy.terms.joint_pos.noise.std=-0.01",
     "env.observations.policy.terms.joint_pos.noise.std=-0.01: expected a number >= 0"),
    ("+env.episode_length_s=nan", "env.episode_length_s=nan: expected a finite number"),
]


@pytest.mark.parametrize(("override", "message"), ENV_PROBES, ids=[p[0] for p in ENV_PROBES])
def test_a_bad_env_value_exits_2_naming_it_before_the_sim_is_built(tmp_path, monkeypatch, capsys, no_sim, override,
                                                                   message):
    code, err = train(tmp_path, monkeypatch, capsys, override)
    assert (code, err) == (2, f"locomimic-train: error: {message}\n")
    assert not run_folders(tmp_path)


AGENT_PROBES = [
    (("agent.algorithm.learning_rate=nan",), "agent.algorithm.learning_rate=nan: expected a positive number"),
    (("agent.algorithm.gamma=1.5",), "agent.algorithm.gamma=1.5: expected a number > 0 and <= 1"),
    (("agent.algorithm.num_learning_epochs=2.5",),
     "agent.algorithm.num_learning_epochs=2.5: expected a positive integer"),
    (("agent.algorithm.num_mini_batches=9",),
     "agent.algorithm.num_mini_batches=9: expected at most num_envs x num_steps_per_env = 8 (one transition a "
     "mini-batch at least)"),
    (("agent=sac", "agent.actor_lr=nan"), "agent.actor_lr=nan: expected a finite number"),
    (("agent=sac", "agent.critic_lr=-0.001"), "agent.critic_lr=-0.001: expected critic_lr > 0"),
    (("agent=sac", "+agent.batch_sise=8"), None),  # a misspelled key: named with the keys there are
    (("agent=tdmpc2", "agent.lr=inf"), "agent.lr=inf: expected a finite number"),
    (("agent=tdmpc2", "agent.simnorm_dim=0"), "agent.simnorm_dim=0: expected simnorm_dim >= 1"),
]


@pytest.mark.parametrize(("overrides", "message"), AGENT_PROBES, ids=[" ".join(p[0]) for p in AGENT_PROBES])
def test_a_bad_agent_value_exits_2_naming_it_and_leaves_no_run(tmp_path, monkeypatch, capsys, overrides, message):
    from locomimic.agents.ppo import runner as ppo_runner

    def built(*args, **kwargs):
        raise AssertionError("the PPO runner was built before the bad value was refused")

    monkeypatch.setattr(ppo_runner.PpoRunner, "__init__", built)
    code, err = train(tmp_path, monkeypatch, capsys, *overrides)
    last = err.splitlines()[-1] if err else ""
    assert code == 2 and len(err.splitlines()) == 1, err
    if message is None:
        assert last.startswith("locomimic-train: error: agent config (sac): SacCfg: unknown key(s) ['batch_sise']")
    else:
        assert last == f"locomimic-train: error: {message}"
    assert not run_folders(tmp_path)


def test_a_size_that_does_not_fit_is_refused_with_the_estimate_and_the_size_that_fits(tmp_path, monkeypatch, capsys,
                                                                                       no_sim):
    code, err = train(tmp_path, monkeypatch, capsys, "env.num_envs=100000000")
    assert code == 2 and len(err.splitlines()) == 1, err
    found = re.fullmatch(r"locomimic-train: error: env\.num_envs=100000000: needs about ([\d.]+) TB \(([\d.]+) kB a "
                         r"world\), the cpu has ([\d.]+) GB free; at most (\d+) worlds fit\n", err)
    assert found, err
    need_tb, world_kb, free_gb, fit = (float(g) for g in found.groups())
    assert math.isclose(need_tb * 1e12, 1e8 * world_kb * 1e3, rel_tol=0.01)
    # the message rounds the free memory and a world's bytes to 3 digits: the bound allows that rounding
    assert 0.9 * free_gb * 1e9 / (world_kb * 1e3) <= fit <= 1.02 * free_gb * 1e9 / (world_kb * 1e3)
    assert not run_folders(tmp_path)


def test_a_rollout_that_does_not_fit_is_refused_before_the_runner_allocates_it(tmp_path, monkeypatch, capsys):
    from locomimic.agents.ppo import runner as ppo_runner

    def built(*args, **kwargs):
        raise AssertionError("the PPO runner was built before its storage was checked")

    monkeypatch.setattr(ppo_runner.PpoRunner, "__init__", built)
    code, err = train(tmp_path, monkeypatch, capsys, "agent.num_steps_per_env=100000000")
    assert code == 2, err
    assert err.startswith("locomimic-train: error: env.num_envs=2: PPO's rollout of 100000000 steps and its update "
                          "need about ")
    assert err.rstrip().endswith("free; not even one world fits")
    assert not run_folders(tmp_path)


def test_good_values_still_train(tmp_path, monkeypatch, capsys):
    code, err = train(tmp_path, monkeypatch, capsys, "+env.sim.timestep=0.005", "+env.decimation=4",
                      "+env.rewards.alive.weight=0.5", "+env.actions.cart.scale=0.8", "agent.algorithm.gamma=1.0")
    assert code == 0, err
    (run,) = run_folders(tmp_path)
    assert (run / "model_1.pt").is_file()


# ---------------------------------------------------------------------- the validator
def test_every_registered_task_passes_the_checks():
    from locomimic.envs.manager_based_rl_env_cfg import check_env_cfg

    for name in list_tasks():
        check_env_cfg(get_task(name).env_cfg())


def test_the_python_api_gets_the_same_checks():
    with pytest.raises(ConfigError, match=r"^env\.decimation=0: expected a positive integer$"):
        locomimic.make("Cartpole", num_envs=2, decimation=0)
    cfg = copy.deepcopy(get_task("Cartpole").env_cfg())  # its entity config is the task module's, shared
    cfg.scene.num_envs = 0
    cfg.sim.timestep = math.nan
    cfg.scene.entities["robot"].actuators[0].stiffness = -1.0
    with pytest.raises(ConfigError) as e:
        locomimic.make("Cartpole", cfg=cfg)
    assert str(e.value) == ("env.num_envs=0: expected a positive integer; "
                            "env.scene.entities.robot.actuators[0].stiffness=-1.0: expected a number >= 0; "
                            "env.sim.timestep=nan: expected a positive number of seconds")


def test_a_subclass_that_changes_a_default_keeps_the_rule():
    from locomimic.envs.manager_based_rl_env_cfg import check_env_cfg

    cfg = get_task("Cartpole").env_cfg()  # CartpoleEnvCfg redefines decimation: int = 2
    assert type(cfg).__dataclass_fields__["decimation"].metadata == {}
    cfg.decimation = -2
    with pytest.raises(ConfigError, match=r"^env\.decimation=-2: expected a positive integer$"):
        check_env_cfg(cfg)


def test_an_episode_shorter_than_one_step_is_refused():
    from locomimic.envs.manager_based_rl_env_cfg import check_env_cfg

    cfg = get_task("Cartpole").env_cfg()
    cfg.episode_length_s = 0.01
    with pytest.raises(ConfigError, match=r"^env\.episode_length_s=0\.01: expected a positive number of seconds, at "
                                          r"least one env step \(0\.02 s\)$"):
        check_env_cfg(cfg)


def test_sac_and_tdmpc2_configs_name_the_agent_key():
    from locomimic.agents.sac.config import SacCfg
    from locomimic.agents.tdmpc2.config import TdMpc2Cfg

    cases = [
        (lambda: SacCfg(gamma=math.nan), "agent.gamma=nan: expected a finite number"),
        (lambda: SacCfg(alpha_lr=0.0), "agent.alpha_lr=0.0: expected alpha_lr > 0"),
        (lambda: SacCfg(batch_size=2.5), "agent.batch_size=2.5: expected an integer"),
        (lambda: SacCfg(critic_hidden_dims=[64, 0]),
         "agent.critic_hidden_dims=[64, 0]: expected critic_hidden_dims >= 1 each"),
        (lambda: SacCfg(v_min=1.0, v_max=0.0), "agent.v_min=1.0, agent.v_max=0.0: expected v_min < v_max"),
        (lambda: TdMpc2Cfg(grad_clip_norm=-1.0), "agent.grad_clip_norm=-1.0: expected grad_clip_norm > 0"),
        (lambda: TdMpc2Cfg(entropy_coef=-1e-4), "agent.entropy_coef=-0.0001: expected entropy_coef >= 0"),
        (lambda: TdMpc2Cfg(planning_dtype="fp8"), "agent.planning_dtype='fp8': expected one of 'float32', 'bfloat16'"),
    ]
    for make, message in cases:
        with pytest.raises(ConfigError) as e:
            make()
        assert str(e.value) == message


# ---------------------------------------------------------------------- the memory estimate
@pytest.mark.parametrize("use_graph", [True, False])
def test_the_sim_estimate_covers_what_warp_allocates_and_stays_within_1_5x(monkeypatch, use_graph):
    """The most bytes warp's CPU allocator holds at once for one more world (sim built and stepped, 4 and 12
    worlds) against :func:`sim_bytes_per_world`: never below, at most 1.5 times."""
    import warp as wp

    from locomimic.scene import Scene
    from locomimic.sim.memory import sim_bytes_per_world

    allocator = wp.get_device("cpu").default_allocator
    allocate, deallocate = allocator.allocate, allocator.deallocate
    held = {"now": 0, "peak": 0}
    sizes: dict[int, int] = {}

    def counting(size):
        held["now"] += size
        held["peak"] = max(held["peak"], held["now"])
        ptr = allocate(size)
        sizes[ptr] = size
        return ptr

    def releasing(ptr, size):
        held["now"] -= sizes.pop(ptr, 0)
        return deallocate(ptr, size)

    cfg = get_task("Cartpole").env_cfg()
    cfg.sim.use_graph = use_graph
    scene = Scene(cfg.scene)
    monkeypatch.setattr(allocator, "allocate", counting)
    monkeypatch.setattr(allocator, "deallocate", releasing)
    peaks = {}
    for n in (4, 12):
        held["now"] = held["peak"] = 0
        sim = Simulation(scene.mj_model, n, "cpu", cfg.sim, scene.mj_data)
        for _ in range(3):
            sim.step(cfg.decimation)
            sim.forward()
        peaks[n] = held["peak"]
        del sim
    allocated = (peaks[12] - peaks[4]) / 8
    estimate = sim_bytes_per_world(scene.mj_model, scene.mj_data, cfg.sim, cfg.decimation)
    assert allocated <= estimate <= 1.5 * allocated, (allocated, estimate)


def test_the_message_of_a_size_that_does_not_fit(monkeypatch):
    monkeypatch.setattr(memory, "free_memory", lambda device: (int(7.8e9), "the cpu"))
    with pytest.raises(ConfigError) as e:
        memory.check_fits(100_000, 152_000, "cpu")
    assert str(e.value) == ("env.num_envs=100000: needs about 15.2 GB (152 kB a world), the cpu has 7.8 GB free; "
                            "at most 51000 worlds fit")
    memory.check_fits(51_000, 152_000, "cpu")  # fits: no error
    with pytest.raises(ConfigError) as e:  # a runner's storage: the env's own bytes come back with a smaller run
        memory.check_fits(4096, 2_000_000, "cpu", needs="the replay buffer needs", taken_per_world=300_000)
    assert str(e.value) == ("env.num_envs=4096: the replay buffer needs about 8.19 GB more (2 MB a world), the cpu has "
                            "7.8 GB free; at most 3900 worlds fit")


def test_free_memory_on_cuda_reads_the_device_and_torch_cache(monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "mem_get_info", lambda device=None: (70_000_000_000, 80_000_000_000))
    monkeypatch.setattr(torch.cuda, "memory_reserved", lambda device=None: 3_000_000_000)
    monkeypatch.setattr(torch.cuda, "memory_allocated", lambda device=None: 1_000_000_000)
    assert memory.free_memory("cuda:1") == (72_000_000_000, "cuda:1")
    assert memory.free_memory("cpu")[1] == "the cpu" and memory.free_memory("cpu")[0] > 0


def test_each_item_of_a_vector_is_described_with_its_unit():
    from locomimic.utils.validation import Bound

    assert Bound(low=0, low_open=True, unit="seconds").describe_each(False) == "positive numbers of seconds"
    assert Bound(low=1, integer=True).describe_each(False) == "positive integers"
    assert Bound(low=0).describe_each(False) == "numbers >= 0"
    assert Bound().describe_each(False) == "finite numbers"
