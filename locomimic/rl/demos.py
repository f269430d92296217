"""Demonstrations: transitions of a good policy, in the env's own observation layout, for off-policy runners.

:class:`Demonstrations` holds ``T`` batched steps of ``W`` worlds, time-major like the replay buffer:
observation groups ``obs`` / ``next_obs`` (the true next observation, pre-reset where an episode ended),
``action`` (the action executed), ``reward``, ``terminated``, ``truncated``. Its iteration yields
:class:`~locomimic.rl.Transition` s, one per step, what a runner's collector would have yielded.

Where they come from (:func:`load_source` picks by the path given to ``agent.demos.source``):

* :func:`collect`: any ``policy(obs) -> action`` callable rolled out in an env. A task that has an expert
  provides it as such a callable (the walker's FSM expert: ``tasks/passive_walker/curriculum/demos.py``);
  the core knows no task.
* a trained policy of any runner of this project, rolled out with :func:`collect`: a run folder
  (:func:`policy_from_run`: its ``config.yaml`` and last checkpoint, built through the agent registry) or
  an exported ONNX file (:func:`policy_from_onnx`).
* a demonstrations file written by :meth:`Demonstrations.save`.

The file (NPZ, ``numpy.load`` reads it without locomimic) records what it was made for, and
:meth:`Demonstrations.load` refuses, in one line naming the file and the field, one made for another task or
other observation or action widths (:class:`DemoSpec`), as motion files are refused:

====================  ==================================================================
``format``, ``version``  ``"locomimic-demos"``, 1
``task``              the registered task name the writer gave (may be empty)
``env_cfg``           the env config's class (``module.QualName``), checked when no task is named
``obs_dims``          JSON ``{group: width}`` of every stored group
``num_actions``       the action width
``source``            what made them (``"fsm expert"``, ``"onnx:policy.onnx"`` ...)
``step_dt``           seconds per env step
``obs.<group>``       ``[T, W, width]`` float32, and ``next_obs.<group>`` alike
``action``            ``[T, W, num_actions]`` float32
``reward``            ``[T, W]`` float32
``terminated``, ``truncated``  ``[T, W]`` bool
====================  ==================================================================
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from locomimic.rl.collector import Collector, Transition
from locomimic.utils.config import ConfigError

FORMAT = "locomimic-demos"
VERSION = 1

Policy = Callable[[TensorDict], torch.Tensor]


@dataclass(frozen=True)
class DemoSpec:
    """What demonstrations must match to feed a runner: the task, the observation groups it reads, the action width."""

    task: str
    """Registered task name; empty: the env config class (``env_cfg``) is compared instead."""
    obs_dims: dict[str, int]
    """``{group: width}`` the consumer reads; the file may hold more groups."""
    num_actions: int
    """The env's action width."""
    env_cfg: str = ""
    """``module.QualName`` of the env config class; empty: not checked."""

    @staticmethod
    def of(env, task: str = "", groups: list[str] | None = None) -> DemoSpec:
        """The spec of ``env``'s groups (all, or ``groups``)."""
        dims = dict(env.observation_dims)
        if groups is not None:
            dims = {g: dims[g] for g in groups}
        return DemoSpec(task, dims, int(env.num_actions), env_config_name(env))


def env_config_name(env) -> str:
    """``module.QualName`` of ``env.cfg``'s class, or ``""`` for an env without a config (a toy env)."""
    cfg = getattr(env, "cfg", None)
    return "" if cfg is None else f"{type(cfg).__module__}.{type(cfg).__qualname__}"


@dataclass
class Demonstrations:
    """``T`` batched steps of ``W`` worlds (time-major, as the replay buffer stores them)."""

    obs: TensorDict  # groups of [T, W, dim]
    action: torch.Tensor  # [T, W, A] executed
    reward: torch.Tensor  # [T, W]
    next_obs: TensorDict  # groups of [T, W, dim]: the true next observation (pre-reset where an episode ended)
    terminated: torch.Tensor  # [T, W] bool
    truncated: torch.Tensor  # [T, W] bool
    task: str = ""
    env_cfg: str = ""
    source: str = ""
    step_dt: float = 0.0

    @property
    def steps(self) -> int:
        return int(self.action.shape[0])

    @property
    def num_worlds(self) -> int:
        return int(self.action.shape[1])

    def __len__(self) -> int:
        """Transitions stored (steps x worlds)."""
        return self.steps * self.num_worlds

    @property
    def obs_dims(self) -> dict[str, int]:
        return {k: int(v.shape[-1]) for k, v in self.obs.items()}

    @property
    def num_actions(self) -> int:
        return int(self.action.shape[-1])

    def __iter__(self) -> Iterator[Transition]:
        """One :class:`Transition` of all ``W`` worlds per step, in order."""
        for t in range(self.steps):
            yield Transition(self.obs[t], self.action[t], self.reward[t], self.next_obs[t], self.terminated[t],
                             self.truncated[t])  # fmt: skip

    def first(self, num_transitions: int) -> Demonstrations:
        """The first ``num_transitions`` (rounded up to whole steps of all worlds; 0: all)."""
        if num_transitions <= 0 or num_transitions >= len(self):
            return self
        t = math.ceil(num_transitions / self.num_worlds)
        return self._replace(slice(0, t))

    def to(self, device: str | torch.device) -> Demonstrations:
        return self._replace(slice(None), device)

    def _replace(self, sl: slice, device: str | torch.device | None = None) -> Demonstrations:
        def move(x):
            return x[sl] if device is None else x[sl].to(device)

        return Demonstrations(move(self.obs), move(self.action), move(self.reward), move(self.next_obs),
                              move(self.terminated), move(self.truncated), self.task, self.env_cfg, self.source,
                              self.step_dt)  # fmt: skip

    # --- the file ---
    def save(self, path: str | Path) -> Path:
        """Write the NPZ file described in the module docstring; returns its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"obs.{k}": v.cpu().numpy().astype(np.float32) for k, v in self.obs.items()}
        arrays |= {f"next_obs.{k}": v.cpu().numpy().astype(np.float32) for k, v in self.next_obs.items()}
        np.savez_compressed(
            path, format=FORMAT, version=VERSION, task=self.task, env_cfg=self.env_cfg, source=self.source,
            step_dt=self.step_dt, obs_dims=json.dumps(self.obs_dims), num_actions=self.num_actions,
            action=self.action.cpu().numpy().astype(np.float32), reward=self.reward.cpu().numpy().astype(np.float32),
            terminated=self.terminated.cpu().numpy(), truncated=self.truncated.cpu().numpy(), **arrays,
        )  # fmt: skip
        return path

    @staticmethod
    def load(path: str | Path, expect: DemoSpec | None = None, device: str | torch.device = "cpu") -> Demonstrations:
        """Read a file written by :meth:`save`; with ``expect``, only the groups it names, after checking
        the task (or env config class), every width and the action width (:class:`ConfigError`, one line)."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"demonstrations {str(path)!r}: no such file")
        try:
            f = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise ConfigError(f"demonstrations {str(path)!r}: not an NPZ file ({e})") from None
        with f:
            if "format" not in f.files or str(f["format"]) != FORMAT:
                raise ConfigError(f"demonstrations {str(path)!r}: not a {FORMAT} file (no format={FORMAT!r} entry)")
            if int(f["version"]) != VERSION:
                raise ConfigError(f"demonstrations {str(path)!r}: version={int(f['version'])}, this locomimic reads {VERSION}")
            meta = {"task": str(f["task"]), "env_cfg": str(f["env_cfg"]), "obs_dims": json.loads(str(f["obs_dims"])),
                    "num_actions": int(f["num_actions"])}  # fmt: skip
            groups = list(meta["obs_dims"]) if expect is None else list(expect.obs_dims)
            if expect is not None:
                _check(path, meta, expect)

            def tensor(key: str) -> torch.Tensor:
                return torch.from_numpy(f[key]).to(device)

            steps, worlds = f["action"].shape[:2]
            obs = TensorDict({g: tensor(f"obs.{g}") for g in groups}, batch_size=[steps, worlds], device=device)
            next_obs = TensorDict({g: tensor(f"next_obs.{g}") for g in groups}, batch_size=[steps, worlds], device=device)
            return Demonstrations(obs, tensor("action"), tensor("reward"), next_obs, tensor("terminated"),
                                  tensor("truncated"), meta["task"], meta["env_cfg"], str(f["source"]),
                                  float(f["step_dt"]))  # fmt: skip

    def check(self, expect: DemoSpec, where: str = "demonstrations") -> None:
        """The same checks as :meth:`load`, for demonstrations already in memory."""
        _check(where, {"task": self.task, "env_cfg": self.env_cfg, "obs_dims": self.obs_dims,
                       "num_actions": self.num_actions}, expect)  # fmt: skip


def _check(path, meta: dict, expect: DemoSpec) -> None:
    name = f"demonstrations {str(path)!r}"
    if expect.task and meta["task"] != expect.task:
        raise ConfigError(f"{name}: recorded for task {meta['task'] or '(none)'!r}, expected {expect.task!r}")
    if not expect.task and expect.env_cfg and meta["env_cfg"] != expect.env_cfg:
        raise ConfigError(f"{name}: recorded in an env of {meta['env_cfg'] or '(unknown)'}, expected {expect.env_cfg}")
    for group, width in expect.obs_dims.items():
        have = meta["obs_dims"].get(group)
        if have is None:
            raise ConfigError(f"{name}: no observation group {group!r} (it holds {sorted(meta['obs_dims'])})")
        if have != width:
            raise ConfigError(f"{name}: observation group {group!r} is {have} wide, expected {width}")
    if meta["num_actions"] != expect.num_actions:
        raise ConfigError(f"{name}: actions are {meta['num_actions']} wide, expected {expect.num_actions}")


# --- rolling a policy out ---


@torch.no_grad()
def collect(env, policy: Policy, num_transitions: int, *, task: str = "", source: str = "",
            action_noise: float | tuple[float, ...] = 0.0, generator: torch.Generator | None = None) -> Demonstrations:
    """Roll ``policy`` out in every world of ``env`` (from a reset) for ``ceil(num_transitions / num_envs)``
    steps and record every group of its observations.

    ``action_noise`` (a std, or one per action) perturbs the executed action, which is what is recorded:
    the transition must be the one the env made (noise widens the states the demonstrations cover).
    """
    if num_transitions < 1:
        raise ConfigError(f"demonstrations: num_transitions={num_transitions}, expected at least 1 to roll a policy out")
    steps = math.ceil(num_transitions / env.num_envs)
    collector = Collector(env)
    noise = torch.as_tensor(action_noise, dtype=torch.float32, device=env.device)
    noisy = any(float(x) > 0 for x in torch.as_tensor(action_noise).flatten())  # decided once, on the host
    rows = []
    for _ in range(steps):
        action = policy(collector.obs).to(env.device)
        if noisy:
            action = action + noise * torch.randn(action.shape, generator=generator, device=env.device)
        t = collector.step(action)
        rows.append(Transition(t.obs.clone(), t.action.clone(), t.reward.clone(), t.next_obs.clone(),
                               t.terminated.clone(), t.truncated.clone()))  # an env may reuse its output memory
    return Demonstrations(
        obs=torch.stack([r.obs for r in rows]), action=torch.stack([r.action for r in rows]),
        reward=torch.stack([r.reward for r in rows]), next_obs=torch.stack([r.next_obs for r in rows]),
        terminated=torch.stack([r.terminated for r in rows]), truncated=torch.stack([r.truncated for r in rows]),
        task=task, env_cfg=env_config_name(env), source=source, step_dt=float(getattr(env, "step_dt", 0.0)),
    )  # fmt: skip


def policy_from_onnx(path: str | Path, env, obs_group: str = "policy") -> Policy:
    """The ``obs -> actions`` of an exported ONNX policy (``locomimic-export``), fed ``obs[obs_group]``."""
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"demonstrations source {str(path)!r}: no such ONNX file")
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    width = session.get_inputs()[0].shape[-1]
    if obs_group not in env.observation_dims:
        raise ConfigError(f"demonstrations obs_group={obs_group!r}: the env has {sorted(env.observation_dims)}")
    if isinstance(width, int) and width != env.observation_dims[obs_group]:
        raise ConfigError(f"demonstrations source {str(path)!r}: the policy reads {width} observations, the env's "
                          f"{obs_group!r} group is {env.observation_dims[obs_group]} wide")  # fmt: skip
    name = session.get_inputs()[0].name

    def act(obs: TensorDict) -> torch.Tensor:
        x = obs[obs_group].detach().cpu().numpy().astype(np.float32)
        return torch.from_numpy(session.run(None, {name: x})[0])

    return act


def policy_from_run(run_dir: str | Path, env, device: str | torch.device = "cpu", task: str = "") -> Policy:
    """The deterministic policy of a ``locomimic-train`` run folder (its ``config.yaml``, last checkpoint),
    rebuilt on ``env`` through the agent registry, whatever its runner."""
    import yaml

    from locomimic.registry import make_runner
    from locomimic.rl.checkpoint import latest_checkpoint

    run_dir = Path(run_dir)
    cfg_path = run_dir / "config.yaml"
    if not cfg_path.is_file():
        raise ConfigError(f"demonstrations source {str(run_dir)!r}: no config.yaml (is it a locomimic run folder?)")
    resolved = yaml.safe_load(cfg_path.read_text())
    if task and resolved.get("task") != task:
        raise ConfigError(f"demonstrations source {str(run_dir)!r}: a run of task {resolved.get('task')!r}, expected {task!r}")
    checkpoint = latest_checkpoint(run_dir)
    if checkpoint is None:
        raise ConfigError(f"demonstrations source {str(run_dir)!r}: no checkpoint model_<iteration>.pt")
    runner = make_runner(resolved["agent_choice"], env, dict(resolved["agent"]), log_dir=None, device=str(device))
    runner.load(checkpoint)
    return lambda obs: runner.act(obs, deterministic=True)


def load_source(source: str | Path, env, expect: DemoSpec, num_transitions: int = 0, obs_group: str = "policy",
                action_noise: float = 0.0, device: str | torch.device = "cpu",
                generator: torch.Generator | None = None) -> Demonstrations:  # fmt: skip
    """Demonstrations from ``source``: a demonstrations file (``.npz``), an ONNX policy (``.onnx``) or a run
    folder, the last two rolled out in ``env`` for ``num_transitions``; checked against ``expect``."""
    path = Path(source)
    if path.suffix == ".npz":
        return Demonstrations.load(path, expect, device).first(num_transitions)
    if path.suffix == ".onnx":
        policy, what = policy_from_onnx(path, env, obs_group), f"onnx:{path}"
    elif path.is_dir():
        policy, what = policy_from_run(path, env, device, expect.task), f"run:{path}"
    else:
        raise ConfigError(f"demonstrations source {str(source)!r}: expected a demonstrations file (.npz), an ONNX "
                          f"policy (.onnx) or a run folder")  # fmt: skip
    demos = collect(env, policy, num_transitions, task=expect.task, source=what, action_noise=action_noise,
                    generator=generator)  # fmt: skip
    return _select(demos, expect).to(device)


def _select(demos: Demonstrations, expect: DemoSpec) -> Demonstrations:
    """Only the groups ``expect`` names, after the checks."""
    demos.check(expect)
    groups = list(expect.obs_dims)
    demos.obs, demos.next_obs = demos.obs.select(*groups), demos.next_obs.select(*groups)
    return demos
