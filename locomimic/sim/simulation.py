"""One ``mjw.Model`` / ``mjw.Data`` for ``num_envs`` worlds, stepped by a captured graph.

The physics substeps are captured once and replayed: as a CUDA graph on GPU, and as warp's CPU
graph on CPU (its C++ replay loop removes the Python cost of each of the solver's kernel launches,
which dominates small CPU runs).

The torch tensors handed out (:attr:`Simulation.data` views, :meth:`model_field`) alias warp
memory; they are created once and never rebound, because a captured graph holds raw pointers.
On CUDA, torch is put on warp's stream so that torch ops and graph launches are ordered without
host synchronisation.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

import mujoco
import numpy as np
import torch
import warp as wp

from locomimic.sim.sim_cfg import SimulationCfg

_DRIVER_WARNING = "Could not find or load the NVIDIA CUDA driver"


def _init_warp_on_cpu_machine() -> None:
    """``wp.init()`` without its native "could not find the CUDA driver" line on stderr.

    Where torch sees no CUDA device the CPU is the only device there is, and the line (printed by
    warp's C++ library, so no warp setting turns it off) is noise in every command's output. Any
    other stderr output of the initialisation is passed on.
    """
    import sys
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            wp.init()
        finally:  # an error of wp.init keeps its output
            os.dup2(saved, 2)
            os.close(saved)
            captured.seek(0)
            lines = captured.read().decode(errors="replace").splitlines(keepends=True)
            sys.stderr.write("".join(line for line in lines if _DRIVER_WARNING not in line))


if os.environ.get("LOCOMIMIC_WARP_VERBOSE", "0") != "1":
    wp.config.quiet = True
    wp.config.log_level = logging.WARNING
    if not torch.cuda.is_available():
        _init_warp_on_cpu_machine()

import mujoco_warp as mjw  # noqa: E402  (after the warp config)


def _torch_device(device: str | torch.device) -> torch.device:
    device = torch.device(device)
    if device.type == "cuda" and device.index is None:
        device = torch.device("cuda", torch.cuda.current_device())
    return device


class DataViews:
    """Zero-copy torch views of ``mjw.Data`` fields, ``[num_envs, ...]`` (quaternions wxyz)."""

    _FIELDS = (
        "qpos", "qvel", "qacc", "ctrl", "act", "qfrc_applied", "xfrc_applied", "xpos", "xquat", "xmat",
        "xipos", "cvel", "subtree_com", "site_xpos", "site_xmat", "geom_xpos", "sensordata",
        "actuator_force", "qfrc_actuator", "qacc_warmstart", "cacc", "cfrc_int", "cfrc_ext", "time",
        "mocap_pos", "mocap_quat", "actuator_length", "actuator_velocity",
    )

    def __init__(self, data: mjw.Data):
        for name in self._FIELDS:
            arr = getattr(data, name, None)
            if arr is None:
                continue
            setattr(self, name, wp.to_torch(arr))


class Simulation:
    """Batched physics over ``num_envs`` worlds of one compiled ``MjModel``."""

    def __init__(
        self,
        mj_model: mujoco.MjModel,
        num_envs: int,
        device: str | torch.device,
        cfg: SimulationCfg,
        mj_data: mujoco.MjData | None = None,
    ):
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = _torch_device(device)
        self.mj_model = mj_model
        self._configure_options(mj_model, cfg)
        self.mj_data = mj_data if mj_data is not None else mujoco.MjData(mj_model)
        mujoco.mj_forward(mj_model, self.mj_data)
        self.wp_device = wp.get_device(str(self.device))
        if self.device.type == "cuda":
            # one stream for torch and warp: ordered without host syncs, and capturable
            torch.cuda.set_stream(wp.stream_to_torch(self.wp_device.stream))
        nconmax, njmax = self._buffer_sizes(mj_model, cfg)
        with wp.ScopedDevice(self.wp_device):
            self.model = mjw.put_model(mj_model)
            if not cfg.warn_solver_limits:
                self.model.opt.warn_overflow &= ~(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
            self.wp_data = mjw.put_data(mj_model, self.mj_data, nworld=num_envs, nconmax=nconmax, njmax=njmax)
        self.nconmax, self.njmax = nconmax, njmax
        self.data = DataViews(self.wp_data)
        self._expanded: set[str] = set()
        self._graphs: dict[str, object] = {}
        self._substep_hooks: list[Callable[[], None]] = []
        self._model_views: dict[str, torch.Tensor] = {}
        self.expand_model_fields(cfg.extra_model_fields)
        # initial state of every world, restored by reset()
        self.default_qpos = self.data.qpos[0].clone()
        self.default_qvel = self.data.qvel[0].clone()

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _configure_options(m: mujoco.MjModel, cfg: SimulationCfg) -> None:
        m.opt.timestep = cfg.timestep
        m.opt.iterations = cfg.iterations
        m.opt.ls_iterations = cfg.ls_iterations
        m.opt.solver = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}[cfg.solver]
        m.opt.integrator = {
            "euler": mujoco.mjtIntegrator.mjINT_EULER,
            "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        }[cfg.integrator]
        if cfg.gravity is not None:
            m.opt.gravity[:] = cfg.gravity

    @staticmethod
    def _buffer_sizes(m: mujoco.MjModel, cfg: SimulationCfg) -> tuple[int, int]:
        """Contact and constraint capacity per world, from the model rather than worst-case constants."""
        if cfg.contacts_per_world is not None:
            nconmax = cfg.contacts_per_world
        elif cfg.nconmax is not None:
            nconmax = cfg.nconmax
        else:
            # geoms that can collide with something; each pair yields at most a few contacts (box-plane: 4)
            collide = int(((m.geom_contype != 0) | (m.geom_conaffinity != 0)).sum())
            nconmax = max(8, min(4 * collide, 256))
        if cfg.njmax is not None:
            njmax = cfg.njmax
        else:
            # pyramidal friction cones: 2 (condim - 1) rows per contact (elliptic: condim), plus limits and equalities
            condim = int(m.geom_condim.max()) if m.ngeom else 3
            rows = condim if m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC else max(2 * (condim - 1), 1)
            njmax = rows * nconmax + int(m.njnt) + 6 * int(m.neq)
        return nconmax, njmax

    # ------------------------------------------------------------------ model fields
    def expand_model_fields(self, names: tuple[str, ...] | list[str]) -> None:
        """Give each world its own copy of the named model fields (for randomization).

        Replaces the shared ``[1, ...]`` warp arrays by tiled ``[num_envs, ...]`` ones and drops
        captured graphs (they hold the old pointers); they are re-captured on the next step.
        """
        new = [n for n in names if n not in self._expanded]
        for name in new:
            arr = getattr(self.model, name, None)
            if not isinstance(arr, wp.array):
                raise ValueError(f"SimulationCfg: model field {name!r} is not an array field of mjw.Model")
            if arr.ndim == 0 or arr.shape[0] != 1:
                raise ValueError(f"model field {name!r} has shape {arr.shape}; expected a shared leading dimension 1")
            host = arr.numpy()
            tiled = np.ascontiguousarray(np.repeat(host, self.num_envs, axis=0))
            setattr(self.model, name, wp.array(tiled, dtype=arr.dtype, device=self.wp_device))
            self._expanded.add(name)
            self._model_views.pop(name, None)
        if new:
            self._graphs.clear()

    def model_field(self, name: str) -> torch.Tensor:
        """Torch view of a model field; ``[num_envs, ...]`` once expanded, ``[1, ...]`` while shared."""
        if name not in self._model_views:
            self._model_views[name] = wp.to_torch(getattr(self.model, name))
        return self._model_views[name]

    # ------------------------------------------------------------------ stepping
    def _run(self, key: str, fn) -> None:
        """Run ``fn`` (warp launches only) as a captured graph, or directly.

        Inside a capture of the whole env step (:class:`~locomimic.envs.step_graph.StepGraph`) the
        launches are recorded into that graph instead (a graph cannot be launched while capturing).
        """
        outer_capture = self.device.type == "cuda" and self.wp_device.stream.is_capturing
        if not self.cfg.use_graph or outer_capture:
            with wp.ScopedDevice(self.wp_device):
                fn()
            return
        graph = self._graphs.get(key)
        if graph is None:
            with wp.ScopedDevice(self.wp_device):
                fn()  # this call's work; it also compiles and loads every kernel before the capture
                with wp.ScopedCapture() as capture:
                    fn()  # recorded only: a capturing stream runs nothing
            self._graphs[key] = capture.graph
            return
        wp.capture_launch(graph)

    def add_substep_hook(self, fn: Callable[[], None]) -> None:
        """Call ``fn()`` after every physics substep of :meth:`step`, inside its captured graph.

        ``fn`` may only launch warp kernels (no torch ops, no host reads): it is recorded once and
        replayed. Captured graphs are dropped, so the next step records the hook too.
        """
        self._substep_hooks.append(fn)
        self._graphs.clear()

    def step(self, substeps: int = 1) -> None:
        """Advance every world by ``substeps`` physics steps (each followed by the substep hooks)."""

        def run():
            for _ in range(substeps):
                mjw.step(self.model, self.wp_data)
                for hook in self._substep_hooks:
                    hook()

        self._run(f"step{substeps}", run)

    def forward(self) -> None:
        """Recompute kinematics (xpos, xquat, site poses, com velocities) from qpos/qvel."""

        def fwd():
            mjw.kinematics(self.model, self.wp_data)
            mjw.com_pos(self.model, self.wp_data)
            mjw.com_vel(self.model, self.wp_data)

        self._run("forward", fwd)

    def full_forward(self) -> None:
        """``mj_forward`` on every world (sensors and contacts too)."""
        self._run("full_forward", lambda: mjw.forward(self.model, self.wp_data))

    # ------------------------------------------------------------------ resets and guards
    def reset(self, env_mask: torch.Tensor) -> None:
        """Restore the default state of the worlds where ``env_mask`` ([num_envs] bool) is set."""
        m = env_mask.unsqueeze(-1)
        d = self.data
        d.qpos.copy_(torch.where(m, self.default_qpos, d.qpos))
        d.qvel.copy_(torch.where(m, self.default_qvel, d.qvel))
        d.qacc_warmstart.masked_fill_(m, 0.0)
        d.xfrc_applied.masked_fill_(m.unsqueeze(-1), 0.0)
        d.qfrc_applied.masked_fill_(m, 0.0)
        if d.act.shape[-1]:
            d.act.masked_fill_(m, 0.0)

    def nonfinite_worlds(self) -> torch.Tensor:
        """``[num_envs]`` bool: worlds whose qpos, qvel or qacc hold NaN/Inf (no host sync)."""
        d = self.data
        return ~(torch.isfinite(d.qpos).all(-1) & torch.isfinite(d.qvel).all(-1) & torch.isfinite(d.qacc).all(-1))
