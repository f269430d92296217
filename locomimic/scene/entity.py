"""An entity is one articulated thing in the scene (a robot, a prop), built from an MjSpec.

The configuration side (:class:`EntityCfg`, :class:`ActuatorCfg`, :class:`InitialStateCfg`) edits
the spec before compilation: PD position actuators per joint-name regex, armature, and the initial
state. The runtime side, :class:`Entity`, holds the index maps into the compiled model; its
:class:`~locomimic.scene.entity_data.EntityData` (``entity.data``, made by :meth:`Entity.bind`)
holds zero-copy views of the simulator's state for this entity's bodies and joints.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco

from locomimic.scene.entity_data import EntityData
from locomimic.utils.validation import non_negative, positive


def resolve_expr(exprs: Sequence[str] | str, names: Sequence[str], what: str, owner: str) -> list[int]:
    """Indices of ``names`` matched (full match) by any of the regexes ``exprs``, in ``names`` order.

    Fails with a message naming the expression and the available names when one matches nothing.
    """
    if isinstance(exprs, str):
        exprs = (exprs,)
    hit: set[int] = set()
    for expr in exprs:
        pattern = re.compile(expr)
        matched = [i for i, n in enumerate(names) if pattern.fullmatch(n)]
        if not matched:
            raise ValueError(f"{owner}: {what} expression {expr!r} matches none of {list(names)}")
        hit.update(matched)
    return sorted(hit)


def resolve_values(values: float | dict[str, float], names: Sequence[str], what: str, owner: str) -> list[float]:
    """Per-name values from a scalar or a ``{regex: value}`` dict (later keys win)."""
    if not isinstance(values, dict):
        return [float(values)] * len(names)
    out: list[float | None] = [None] * len(names)
    for expr, value in values.items():
        for i in resolve_expr(expr, names, what, owner):
            out[i] = float(value)
    missing = [n for n, v in zip(names, out) if v is None]
    if missing:
        raise ValueError(f"{owner}: no {what} given for {missing}")
    return out  # type: ignore[return-value]


@dataclass(kw_only=True)
class ActuatorCfg:
    """A group of PD position actuators: torque = kp (target - q) - kd qdot, clipped to the effort limit."""

    joint_names_expr: tuple[str, ...]
    """Regexes (full match) of the joints this group drives."""
    stiffness: float | dict[str, float] = field(metadata=non_negative())
    """Proportional gain kp [N m / rad or N / m], a scalar or ``{joint regex: value}``."""
    damping: float | dict[str, float] = field(metadata=non_negative())
    """Derivative gain kd [N m s / rad]."""
    effort_limit: float | dict[str, float] = field(metadata=positive())
    """Symmetric force/torque limit of the actuator."""
    armature: float | dict[str, float] = field(default=0.0, metadata=non_negative())
    """Reflected rotor inertia added to the joint [kg m^2]."""


@dataclass(kw_only=True)
class InitialStateCfg:
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Root position in the env frame (floating-base entities)."""
    rot: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """Root orientation, wxyz."""
    joint_pos: dict[str, float] = field(default_factory=lambda: {".*": 0.0})
    """``{joint regex: position}``; joints not matched keep 0."""
    joint_vel: dict[str, float] = field(default_factory=lambda: {".*": 0.0})
    """``{joint regex: velocity}``; joints not matched keep 0."""


@dataclass(kw_only=True)
class EntityCfg:
    spec_fn: Callable[[], mujoco.MjSpec]
    """Builds a fresh MjSpec of the entity (e.g. ``lambda: mujoco.MjSpec.from_file(path)``)."""
    init_state: InitialStateCfg = field(default_factory=InitialStateCfg)
    """The default state: what ``Simulation.reset`` restores and events offset."""
    actuators: tuple[ActuatorCfg, ...] = ()
    """PD position actuator groups added to the spec; a joint may belong to one group at most."""
    soft_joint_pos_limit_factor: float = field(default=1.0, metadata=positive())
    """Soft limits are this fraction of the joint range, about its centre (for joint-limit penalties)."""


def joint_names_of(spec: mujoco.MjSpec) -> list[str]:
    """Names of the spec's actuatable (hinge / slide) joints in tree order."""
    return [
        j.name
        for j in spec.joints
        if int(j.type) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    ]


def add_pd_actuators(spec: mujoco.MjSpec, actuators: Sequence[ActuatorCfg], owner: str = "entity") -> list[str]:
    """Add one position actuator per matched joint and set its armature; returns actuated joint names.

    Actuators are added in the spec's joint order (not the config's group order), so the actuator
    order is the robot's joint order whatever the grouping.
    """
    names = joint_names_of(spec)
    kp = [None] * len(names)
    kd, effort, armature = list(kp), list(kp), list(kp)
    for group in actuators:
        idx = resolve_expr(group.joint_names_expr, names, "joint", owner)
        sub = [names[i] for i in idx]
        for i, p, d, e, a in zip(
            idx,
            resolve_values(group.stiffness, sub, "stiffness", owner),
            resolve_values(group.damping, sub, "damping", owner),
            resolve_values(group.effort_limit, sub, "effort_limit", owner),
            resolve_values(group.armature, sub, "armature", owner),
        ):
            if kp[i] is not None:
                raise ValueError(f"{owner}: joint {names[i]!r} is matched by two actuator groups")
            kp[i], kd[i], effort[i], armature[i] = p, d, e, a
    actuated = []
    for i, name in enumerate(names):
        if kp[i] is None:
            continue
        joint = spec.joint(name)
        joint.armature = armature[i]
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp[i], kv=kd[i])
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-effort[i], effort[i]]
        actuated.append(name)
    return actuated


class Entity:
    """One entity of the compiled scene: its bodies, joints, actuators, sites and geoms as ids into
    the model and names without the ``"<name>/"`` prefix, and its default state."""

    def __init__(self, name: str, cfg: EntityCfg, model: mujoco.MjModel):
        self.name = name
        self.cfg = cfg
        prefix = f"{name}/"
        strip = lambda s: s.removeprefix(prefix)  # noqa: E731
        self.body_ids = [i for i in range(model.nbody) if model.body(i).name.startswith(prefix)]
        self.body_names = [strip(model.body(i).name) for i in self.body_ids]
        if not self.body_ids:
            raise ValueError(f"entity {name!r} has no bodies")
        self.root_body_id = self.body_ids[0]
        bodies = set(self.body_ids)
        joints = [j for j in range(model.njnt) if int(model.jnt_bodyid[j]) in bodies]
        free = [j for j in joints if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        self.is_floating = bool(free)
        if self.is_floating:
            self.root_qpos_adr = int(model.jnt_qposadr[free[0]])
            self.root_dof_adr = int(model.jnt_dofadr[free[0]])
        hinge_slide = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        self.joint_model_ids = [j for j in joints if int(model.jnt_type[j]) in hinge_slide]
        self.joint_names = [strip(model.joint(j).name) for j in self.joint_model_ids]
        self.joint_qpos_adr = [int(model.jnt_qposadr[j]) for j in self.joint_model_ids]
        self.joint_dof_adr = [int(model.jnt_dofadr[j]) for j in self.joint_model_ids]
        self.actuator_ids = [a for a in range(model.nu) if model.actuator(a).name.startswith(prefix)]
        self.actuator_names = [strip(model.actuator(a).name) for a in self.actuator_ids]
        # joint index (within this entity) driven by each actuator; -1 for one on a tendon (a muscle) or site
        joint_index = {jid: k for k, jid in enumerate(self.joint_model_ids)}
        on_joint = lambda a: int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)  # noqa: E731
        self.actuator_joint_ids = [
            joint_index[int(model.actuator_trnid[a, 0])] if on_joint(a) else -1 for a in self.actuator_ids
        ]
        self.site_ids = [i for i in range(model.nsite) if int(model.site_bodyid[i]) in bodies]
        self.site_names = [strip(model.site(i).name) for i in self.site_ids]
        self.geom_ids = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies]
        self.body_mass = [float(model.body_mass[i]) for i in self.body_ids]

        owner = f"entity {name!r}"
        init = cfg.init_state
        self.default_joint_pos_list = self._values_or_zero(init.joint_pos, owner)
        self.default_joint_vel_list = self._values_or_zero(init.joint_vel, owner)
        ranges = model.jnt_range[self.joint_model_ids]
        limited = model.jnt_limited[self.joint_model_ids].astype(bool)
        mid, half = (ranges[:, 0] + ranges[:, 1]) / 2, (ranges[:, 1] - ranges[:, 0]) / 2
        f = cfg.soft_joint_pos_limit_factor
        self.soft_joint_pos_limits_list = [
            (float(m - f * h), float(m + f * h)) if lim else (float("-inf"), float("inf"))
            for m, h, lim in zip(mid, half, limited)
        ]
        self.data: EntityData | None = None

    def _values_or_zero(self, values: dict[str, float], owner: str) -> list[float]:
        out = [0.0] * len(self.joint_names)
        for expr, value in values.items():
            for i in resolve_expr(expr, self.joint_names, "joint", owner) if self.joint_names else []:
                out[i] = float(value)
        return out

    # ------------------------------------------------------------------ lookups
    def find_bodies(self, exprs) -> tuple[list[int], list[str]]:
        ids = resolve_expr(exprs, self.body_names, "body", f"entity {self.name!r}")
        return ids, [self.body_names[i] for i in ids]

    def find_joints(self, exprs) -> tuple[list[int], list[str]]:
        ids = resolve_expr(exprs, self.joint_names, "joint", f"entity {self.name!r}")
        return ids, [self.joint_names[i] for i in ids]

    def find_sites(self, exprs) -> tuple[list[int], list[str]]:
        ids = resolve_expr(exprs, self.site_names, "site", f"entity {self.name!r}")
        return ids, [self.site_names[i] for i in ids]

    def write_initial_qpos(self, qpos) -> None:
        """Write the configured initial state into a host ``qpos`` vector (before the sim is built)."""
        init = self.cfg.init_state
        if self.is_floating:
            a = self.root_qpos_adr
            qpos[a : a + 3] = init.pos
            qpos[a + 3 : a + 7] = init.rot
        for adr, value in zip(self.joint_qpos_adr, self.default_joint_pos_list):
            qpos[adr] = value

    def bind(self, sim) -> None:
        """Create the batched views once the simulation exists."""
        self.data = EntityData(self, sim)
