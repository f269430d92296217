"""The physics options of a :class:`~locomimic.sim.Simulation`, apart from it: a task's config imports this
without warp or mujoco_warp (a command checks a config before the simulator is loaded)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from locomimic.utils.validation import at_least, positive


@dataclass(kw_only=True)
class SimulationCfg:
    timestep: float = field(default=0.005, metadata=positive("seconds"))
    """Physics step [s]."""
    iterations: int = field(default=10, metadata=at_least(1))
    """Constraint solver iterations."""
    ls_iterations: int = field(default=20, metadata=at_least(1))
    """Line-search iterations of the Newton/CG solver."""
    solver: Literal["newton", "cg"] = "newton"
    """Constraint solver: Newton or conjugate gradient."""
    integrator: Literal["euler", "implicitfast"] = "implicitfast"
    """Semi-implicit Euler, or MuJoCo's ``implicitfast`` (implicit in velocity: damping and actuator
    velocity gains, without the Coriolis derivatives)."""
    gravity: tuple[float, float, float] | None = None
    """Override the model's gravity (e.g. the passive walker's rotated gravity)."""
    nconmax: int | None = field(default=None, metadata=at_least(0))
    """Contacts per world; None sizes from the model (``contacts_per_geom_pair`` x colliding pairs, capped)."""
    njmax: int | None = field(default=None, metadata=at_least(0))
    """Constraint rows per world; None sizes from the model."""
    contacts_per_world: int | None = field(default=None, metadata=at_least(0))
    """Shortcut: set both buffers from a contact budget per world."""
    use_graph: bool = True
    """Capture the physics substeps once and replay them: a CUDA graph on GPU, warp's CPU graph
    (a C++ replay loop, no Python per kernel) on CPU."""
    warn_solver_limits: bool = False
    """mujoco_warp's per-step print when the solver or line search hits ``iterations`` /
    ``ls_iterations``: expected with capped iterations (off by default); buffer overflow warnings
    (contacts, constraint rows) stay on."""
    nan_guard: bool = True
    """Reset worlds whose state is not finite instead of propagating NaN."""
    extra_model_fields: tuple[str, ...] = field(default_factory=tuple)
    """Model fields to make per-world from the start (randomization events add theirs)."""
