"""Demonstrations off (no source, beta = 0) leave every off-policy runner's updates bitwise as they were.

The digests in ``tests/data/offpolicy_updates.json`` were recorded from the code *before* demonstrations
existed (commit a0a34dc, "tests: golden digests of the SAC, MeanSAC and TD-MPC2 updates ..."), with
``python tests/test_offpolicy_unchanged.py --record``: a SHA-256 over every parameter, buffer and optimizer
tensor after a short ``learn`` on the point-mass toy env, one thread, CPU. Float results depend on the
torch build and the CPU, so the digests are compared only where they were recorded (same torch
version and machine); elsewhere that check skips, naming why, and the second check below still runs:
a config that spells the demonstrations out as off gives bitwise the same updates as one that does
not mention them.

The walker's imitation schedule (beta of BC-seeded PPO) is pinned the same way: its values before and
after it moved to :mod:`locomimic.rl.schedule`.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_envs, when run as a script
from toy_envs import PointMassEnv  # noqa: E402

from locomimic.agents.sac import SacRunner, SacCfg, mean_sac_cfg  # noqa: E402
from locomimic.agents.tdmpc2 import TdMpc2Cfg, TdMpc2Runner  # noqa: E402

GOLDEN = Path(__file__).with_name("data") / "offpolicy_updates.json"

SAC_SMALL = dict(actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32], batch_size=64, buffer_capacity_per_env=64,
                 learning_starts=2, log_interval=1000, save_interval=1000)  # fmt: skip
TDMPC2_SMALL = dict(latent_dim=32, enc_dim=64, mlp_dim=64, num_bins=51, horizon=3, batch_size=32, updates_per_collect=2,
                    mppi_iterations=2, num_samples=32, num_pi_trajs=4, num_elites=4, explore_envs=2, seed_iterations=4,
                    buffer_size=10_000, log_interval=1000, save_interval=1000)  # fmt: skip
ITERATIONS = 12
SCHEDULE_POINTS = (0, 1, 3, 7, 15, 16, 40)
DEMOS_OFF = {"source": "", "bc_coef": 0.0}


def _digest(tensors: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    for key in sorted(tensors):
        t = tensors[key].detach().cpu().contiguous()
        h.update(key.encode())
        h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.float().numpy().tobytes())
    return h.hexdigest()


def _flatten(prefix: str, obj, out: dict) -> dict:
    if isinstance(obj, torch.Tensor):
        out[prefix] = obj
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}", v, out)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _flatten(f"{prefix}.{i}", v, out)
    return out


def _sac_state(cfg: dict) -> dict:
    runner = SacRunner(PointMassEnv(8, seed=0, max_episode_length=20), SacCfg.from_dict(cfg), logger_backend="none")
    runner.learn(ITERATIONS)
    return _flatten("sac", runner.alg.training_state(), {})


def _tdmpc2_state(cfg: dict) -> dict:
    runner = TdMpc2Runner(PointMassEnv(4, seed=0, max_episode_length=20), TdMpc2Cfg.from_dict(cfg), logger_backend="none")
    runner.learn(ITERATIONS)
    return _flatten("tdmpc2", {"model": runner.model.state_dict(), "agent": runner.agent.state_dict()}, {})


RUNS = {
    "sac": lambda extra: _sac_state({**SAC_SMALL, **extra}),
    "meansac": lambda extra: _sac_state(mean_sac_cfg(**SAC_SMALL).to_dict() | extra),
    "tdmpc2": lambda extra: _tdmpc2_state({**TDMPC2_SMALL, **extra}),
}


def _schedule_values() -> dict[str, list[float]]:
    from locomimic.agents.ppo.imitation import ImitationSchedule

    return {shape: [ImitationSchedule(coef=10.0, anneal_iterations=16, schedule=shape).beta(t) for t in SCHEDULE_POINTS]
            for shape in ("linear", "exponential")}  # fmt: skip


def _platform() -> dict[str, str]:
    return {"torch": torch.__version__, "machine": platform.machine(), "processor": platform.processor()}


def _record() -> None:
    torch.set_num_threads(1)
    data = {"platform": _platform(), "digests": {name: _digest(run({})) for name, run in RUNS.items()},
            "schedule": _schedule_values()}  # fmt: skip
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {GOLDEN}")


@pytest.mark.usefixtures("single_thread")
@pytest.mark.parametrize("name", list(RUNS))
def test_updates_equal_the_recorded_ones(name):
    golden = json.loads(GOLDEN.read_text())
    if golden["platform"] != _platform():
        pytest.skip(f"digests recorded on {golden['platform']}, this is {_platform()}")
    assert _digest(RUNS[name]({})) == golden["digests"][name]


@pytest.mark.usefixtures("single_thread")
@pytest.mark.parametrize("name", list(RUNS))
def test_demonstrations_spelled_out_as_off_change_nothing(name):
    assert _digest(RUNS[name]({"demos": DEMOS_OFF})) == _digest(RUNS[name]({}))


def test_imitation_schedule_values_are_unchanged():
    golden = json.loads(GOLDEN.read_text())["schedule"]
    assert _schedule_values() == golden  # exact: the same float arithmetic


if __name__ == "__main__" and "--record" in sys.argv:
    _record()
