"""Checks of a config's numbers before any work starts, named as the command line names them.

:func:`check_config` walks a config dataclass tree (dataclasses, the dicts of terms, ``params`` dicts,
lists and tuples) and checks every int and float in it:

- finite (no NaN, no infinity), always;
- an integer where the field's type is ``int``, and one of the choices where it is a ``Literal``;
- inside the range a field declares next to its definition, ``field(default=0.005, metadata=positive("seconds"))``
  (:func:`positive`, :func:`at_least`, :func:`count`, :func:`between`, :func:`non_negative`,
  :func:`ordered_pair`). A subclass that redefines a field's default keeps the rule its base class declared.

A plain dict config (PPO's rsl-rl dict) has no fields: its rules are a table by dotted key, passed as
``rules``. Rules across fields (``v_min < v_max``) are :func:`check_rules`.

Terms' ``params`` dicts have no fields to declare rules on; the few names with a meaning of their own
(:func:`_param_bound`: ``std`` > 0, ``*_range`` / ``bounds`` pairs low <= high) are checked by name.

Every value that fails is named in one :class:`~locomimic.utils.config.ConfigError` line:
``env.sim.timestep=-0.01: expected a positive number of seconds``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, Union

from locomimic.utils.config import ConfigError

RULE = "bound"
"""The ``field(metadata=...)`` key of a field's :class:`Bound`."""


@dataclass(frozen=True)
class Bound:
    """The range a number may take: ``low <= x`` (``low < x`` when ``low_open``) and ``x <= high``;
    with ``pair``, the value is a ``(low, high)`` pair whose first element is at most its second."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    pair: bool = False
    integer: bool = False
    """An integer even where no type hint says so (a dict's value)."""
    unit: str = ""

    def allows(self, x: float) -> bool:
        if self.low is not None and (x <= self.low if self.low_open else x < self.low):
            return False
        return self.high is None or x <= self.high

    def describe(self, integer: bool) -> str:
        """What is allowed, as the error says it: ``a positive integer``, ``a number >= 0``..."""
        unit = f" {self.unit}" if self.unit else ""
        integer = integer or self.integer
        if self.pair:
            above = "" if self.low is None else f", both >= {self.low:g}"
            return f"a (low, high) pair with low <= high{above}"
        if integer:
            if self.low == 1 and not self.low_open:
                return f"a positive integer{unit}"
            if self.low is not None:
                return f"an integer {'>' if self.low_open else '>='} {self.low:g}{unit}"
            return f"an integer{unit}"
        if self.low == 0 and self.low_open and self.high is None:
            return f"a positive number{' of' + unit if unit else ''}"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"<= {self.high:g}")
        return f"a number {' and '.join(parts)}{unit}" if parts else "a finite number"

    def describe_each(self, integer: bool) -> str:
        """What each item of a vector may be: ``positive integers``, ``numbers >= 0``, ``positive numbers of
        seconds``, ``finite numbers``."""
        one = self.describe(integer)
        for singular, plural in PLURALS:
            if one.startswith(singular):
                return plural + one.removeprefix(singular)
        return one


PLURALS = (("a positive integer", "positive integers"), ("a positive number", "positive numbers"),
           ("an integer", "integers"), ("a number", "numbers"), ("a finite number", "finite numbers"))


def positive(unit: str = "") -> dict:
    """``field(metadata=...)`` of a number > 0 (``unit="seconds"``: "expected a positive number of seconds")."""
    return {RULE: Bound(low=0, low_open=True, unit=unit)}


def at_least(low: float, high: float | None = None) -> dict:
    """``field(metadata=...)`` of a number (an integer where the field is an ``int``) ``low <= x <= high``."""
    return {RULE: Bound(low=low, high=high)}


def count(low: int = 1) -> dict:
    """``field(metadata=...)`` or ``rules`` entry of an integer >= ``low`` (each item of a list of them)."""
    return {RULE: Bound(low=low, integer=True)}


def between(low: float, high: float, low_open: bool = False) -> dict:
    """``field(metadata=...)`` or ``rules`` entry of a number in ``[low, high]`` (``(low, high]`` when ``low_open``)."""
    return {RULE: Bound(low=low, high=high, low_open=low_open)}


def non_negative() -> dict:
    """``field(metadata=...)`` of a number (or each number of a tuple or ``{regex: value}`` dict) >= 0."""
    return {RULE: Bound(low=0)}


def ordered_pair(low: float | None = None) -> dict:
    """``field(metadata=...)`` of a ``(low, high)`` pair with low <= high (and both >= ``low`` when given)."""
    return {RULE: Bound(low=low, pair=True)}


def _param_bound(name: str) -> Bound | None:
    """The rule of a term's ``params[name]``: the names whose meaning is the same in every term."""
    if name == "std":  # the width of a Gaussian kernel exp(-err / std**2)
        return Bound(low=0, low_open=True)
    if name.endswith(("range", "ranges", "range_s", "bounds")):
        return Bound(pair=True)
    return None


def check_config(cfg: Any, prefix: str, renames: dict[str, str] | None = None,
                 rules: dict[str, dict] | None = None) -> None:
    """Raise one ConfigError naming every number of ``cfg`` that is not finite, not an integer where one
    is expected, not one of a ``Literal``'s choices, or outside its field's :class:`Bound`.

    Keys are ``prefix.field.key...`` (``env.rewards.alive.weight``); ``renames`` maps a key to the one the
    command line uses (``{"env.scene.num_envs": "env.num_envs"}``); ``rules`` gives the rules of keys
    below ``prefix`` that no field declares (``{"algorithm.gamma": between(0, 1, low_open=True)}``).
    """
    errors: list[str] = []
    table = {f"{prefix}.{k}": v[RULE] for k, v in (rules or {}).items()}
    _Walk(errors, renames or {}, table).visit(cfg, prefix, None, None, ())
    if errors:
        raise ConfigError("; ".join(dict.fromkeys(errors)))


def check_rules(cfg: Any, rules: dict[str, bool], prefix: str) -> None:
    """Raise one ConfigError naming every rule across fields that fails (``{"v_min < v_max": ok}``) with the
    values of the fields it names: ``agent.v_min=1.0, agent.v_max=0.0: expected v_min < v_max``."""
    fields = {f.name for f in dataclasses.fields(cfg)}
    failed = []
    for rule, ok in rules.items():
        if not ok:
            names = [n for n in dict.fromkeys(re.findall(r"[A-Za-z_]\w*", rule)) if n in fields]
            values = ", ".join(f"{prefix}.{n}={getattr(cfg, n)!r}" for n in names)
            failed.append(f"{values}: expected {rule}")
    if failed:
        raise ConfigError("; ".join(failed))


class _Walk:
    def __init__(self, errors: list[str], renames: dict[str, str], rules: dict[str, Bound]):
        self.errors = errors
        self.renames = renames
        self.rules = rules

    def fail(self, key: str, value: Any, expected: str) -> None:
        self.errors.append(f"{self.renames.get(key, key)}={value!r}: expected {expected}")

    def visit(self, value: Any, key: str, hint: Any, bound: Bound | None, parents: tuple[int, ...]) -> None:
        if id(value) in parents:  # a config that contains itself
            return
        kinds, choices = _hint_kinds(hint)
        bound = bound or self.rules.get(key)
        if value is None:
            return
        if kinds and kinds <= {int, float} and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
            self.fail(key, value, bound.describe(kinds == {int}) if bound else "a number")  # e.g. a string
        elif isinstance(value, bool):
            return
        elif isinstance(value, numbers.Real):
            self.number(value, key, kinds, bound)
        elif isinstance(value, str):
            if choices and value not in choices:
                self.fail(key, value, "one of " + ", ".join(repr(c) for c in choices))
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            hints = _type_hints(type(value))
            inside = (*parents, id(value))
            for f in dataclasses.fields(value):
                sub = getattr(value, f.name)
                if f.name == "params" and isinstance(sub, dict):
                    for name, param in sub.items():
                        self.visit(param, f"{key}.params.{name}", None, _param_bound(str(name)), inside + (id(sub),))
                    continue
                self.visit(sub, f"{key}.{f.name}", hints.get(f.name), _field_bound(type(value), f.name), inside)
        elif isinstance(value, dict):
            for k, v in value.items():
                self.visit(v, f"{key}.{k}", _value_hint(hint), bound, (*parents, id(value)))
        elif isinstance(value, (list, tuple)):
            self.sequence(value, key, hint, bound, parents)

    def number(self, x: numbers.Real, key: str, kinds: set, bound: Bound | None) -> None:
        integer = kinds == {int} or (bound is not None and bound.integer)
        if bound is not None and bound.pair:  # a lone number among pairs (a term's own meaning): finite
            bound = None
        if not math.isfinite(x):
            self.fail(key, x, bound.describe(integer) if bound else ("an integer" if integer else "a finite number"))
        elif integer and not isinstance(x, numbers.Integral):
            self.fail(key, x, bound.describe(True) if bound else "an integer")
        elif bound is not None and not bound.allows(x):
            self.fail(key, x, bound.describe(integer))

    def sequence(self, seq: list | tuple, key: str, hint: Any, bound: Bound | None, parents: tuple[int, ...]) -> None:
        nums = [v for v in seq if isinstance(v, numbers.Real) and not isinstance(v, bool)]
        if seq and len(nums) == len(seq):  # a vector: judged as a whole, named as a whole
            integers = _item_hint(hint) is int or (bound is not None and bound.integer)
            each = (bound or Bound()).describe_each(integers)
            if integers and not all(isinstance(v, numbers.Integral) for v in seq):
                self.fail(key, seq, each)
            elif bound is not None and bound.pair:
                ok = len(seq) == 2 and all(math.isfinite(v) for v in seq) and seq[0] <= seq[1]
                ok = ok and (bound.low is None or seq[0] >= bound.low)
                if not ok:
                    self.fail(key, seq, bound.describe(False))
            elif not all(math.isfinite(v) for v in seq) or (bound is not None and not all(map(bound.allows, seq))):
                self.fail(key, seq, each)
            return
        for i, v in enumerate(seq):
            self.visit(v, f"{key}[{i}]", _item_hint(hint), bound, (*parents, id(seq)))


def _field_bound(cls: type, name: str) -> Bound | None:
    """The field's declared rule, from the nearest class of the MRO that declares one (a subclass that only
    changes a default keeps its base's rule)."""
    for klass in cls.__mro__:
        f = klass.__dict__.get("__dataclass_fields__", {}).get(name)
        if f is not None and RULE in f.metadata:
            return f.metadata[RULE]
    return None


_HINTS: dict[type, dict[str, Any]] = {}


def _type_hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        try:
            _HINTS[cls] = typing.get_type_hints(cls)
        except Exception:  # an annotation that does not evaluate: no type checks for this class
            _HINTS[cls] = {}
    return _HINTS[cls]


def _union_args(hint: Any) -> tuple:
    if typing.get_origin(hint) in (Union, types.UnionType):
        return tuple(a for a in typing.get_args(hint) if a is not type(None))
    return () if hint is None else (hint,)


def _hint_kinds(hint: Any) -> tuple[set, tuple]:
    """``({int}, ())`` for ``int | None``; ``(set(), ("newton", "cg"))`` for a ``Literal``."""
    args = _union_args(hint)
    literals = [a for a in args if typing.get_origin(a) is Literal]
    if literals and len(literals) == len(args):
        return set(), tuple(c for a in literals for c in typing.get_args(a))
    plain = all(type(a) is type for a in args)  # int, float, str: not dict[str, float] or Callable[...]
    return (set(args) if plain else set()), ()


def _value_hint(hint: Any) -> Any:
    """The value type of ``dict[str, X]`` (among a union's members), else None."""
    for a in _union_args(hint):
        if typing.get_origin(a) is dict and len(typing.get_args(a)) == 2:
            return typing.get_args(a)[1]
    return None


def _item_hint(hint: Any) -> Any:
    """The item type of ``tuple[X, ...]`` or ``list[X]``, else None."""
    for a in _union_args(hint):
        args = typing.get_args(a)
        if typing.get_origin(a) in (list, tuple) and args and (len(args) == 1 or args[1] is Ellipsis):
            return args[0]
    return None
