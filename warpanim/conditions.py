"""Conditions of movements, as data (the paper's three kinds), combinable with All / Any / Not.

    Support("left_foot")                      # some point of the group touches
    Support("left_foot", present=False)       # none of them touches
    Support("feet", all=True)                 # every point of the group touches
    Coordinate("knee_flex_l", near=0.5, within=0.05)           # |p - 0.5| <= 0.05 rad
    Coordinate("knee_flex_l", near="ideal", within=0.1)       # |p - current ideal value| <= 0.1
    Coordinate("knee_flex_l", near="depth", within=0.05, relative=True)  # within 5 % of the DOF's range
    Elapsed(at_least=0.3)                     # at least 0.3 s since the movement began
    Elapsed(at_least=1.0, relative=True)      # at least its nominal duration
    All(c1, c2), Any(c1, c2), Not(c)

Numbers may be expressions over the movement's parameters (``warpanim.expr``), resolved per
instance when the movement starts. A support group is a group of the character
(``Character.support_group``): a named group, a body (all its points), a point or a pattern.

On the device (kernels/conditions.py) a condition is a postfix program of leaves and
combinators; each leaf's two numbers (centre and radius, or the elapsed interval) live per
instance and track.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .expr import Expr

# program op codes, shared with kernels/conditions.py
OP_TRUE, OP_SUPPORT, OP_COORD, OP_ELAPSED, OP_AND, OP_OR, OP_NOT = range(7)
MAX_STACK = 16


class ConditionError(ValueError):
    pass


class Condition:
    """Base of the condition kinds; see the module docstring."""

    def leaves(self):
        return [self]

    def __and__(self, other):
        return All(self, other)

    def __or__(self, other):
        return Any(self, other)

    def __invert__(self):
        return Not(self)


def _expr(x, what):
    try:
        return x if isinstance(x, Expr) else Expr(x)
    except ValueError as e:
        raise ConditionError(f"{what}: {e}") from None


@dataclasses.dataclass(frozen=True, eq=False)
class Support(Condition):
    """Points of a support group touch (present) or not (absent): any of them, or all with all=True.
    present=False is the negation: no point touches (or, with all=True, not every point)."""

    group: str
    present: bool = True
    all: bool = False

    def __str__(self):
        q = ("every point of " if self.all else "") + f"'{self.group}'"
        return f"{q} {'touches' if self.present else 'does not touch'}"


@dataclasses.dataclass(frozen=True, eq=False)
class Coordinate(Condition):
    """DOF ``dof`` within ``within`` of ``near``: a value (rad or m) or "ideal", its current ideal
    value. relative=True: ``within`` is a fraction of the DOF's range of motion."""

    dof: str
    near: object = "ideal"
    within: object = 0.05
    relative: bool = False

    def __post_init__(self):
        if not (isinstance(self.near, str) and self.near == "ideal"):
            object.__setattr__(self, "near", _expr(self.near, f"Coordinate('{self.dof}') near"))
        object.__setattr__(self, "within", _expr(self.within, f"Coordinate('{self.dof}') within"))

    @property
    def ideal(self) -> bool:
        return isinstance(self.near, str)

    def __str__(self):
        w = f"{self.within!r}" + (" of its range" if self.relative else "")
        return f"'{self.dof}' within {w} of {'its ideal' if self.ideal else repr(self.near)}"


@dataclasses.dataclass(frozen=True, eq=False)
class Elapsed(Condition):
    """Time since the movement began in [at_least, at_most] (s), or in those multiples of its
    nominal duration with relative=True."""

    at_least: object = 0.0
    at_most: object = math.inf
    relative: bool = False

    def __post_init__(self):
        object.__setattr__(self, "at_least", _expr(self.at_least, "Elapsed at_least"))
        object.__setattr__(self, "at_most", _expr(self.at_most, "Elapsed at_most"))

    def __str__(self):
        unit = " x duration" if self.relative else " s"
        return f"elapsed in [{self.at_least!r}, {self.at_most!r}]{unit}"


@dataclasses.dataclass(frozen=True, eq=False, init=False)
class All(Condition):
    parts: tuple

    def __init__(self, *parts):
        object.__setattr__(self, "parts", tuple(_condition(p) for p in parts))

    def leaves(self):
        return [leaf for p in self.parts for leaf in p.leaves()]

    def __str__(self):
        return "all(" + ", ".join(map(str, self.parts)) + ")"


@dataclasses.dataclass(frozen=True, eq=False, init=False)
class Any(All):
    def __str__(self):
        return "any(" + ", ".join(map(str, self.parts)) + ")"


@dataclasses.dataclass(frozen=True, eq=False)
class Not(Condition):
    part: Condition

    def __post_init__(self):
        _condition(self.part)

    def leaves(self):
        return self.part.leaves()

    def __str__(self):
        return f"not({self.part})"


def _condition(c):
    if not isinstance(c, Condition):
        raise ConditionError(f"expected a condition (Support, Coordinate, Elapsed, All, Any, Not), got {c!r}")
    return c


# ------------------------------------------------------------------------------ compiling


def compile_condition(c: Condition | None, ch, groups: list[str], leaf_base: int = 0):
    """Postfix program [(op, arg, leaf)] of a condition (None: always true) for character ch.

    arg: 4 x the support group's index in ``groups`` (appended to when new) + 2 all + present,
    or 2 x the DOF + ideal; leaf: the index of the leaf's two per-instance numbers, from
    leaf_base on. Returns the program and the leaves in leaf order."""
    prog, leaves, depth = [], [], [0, 0]

    def push(op, arg=0, leaf=-1, pops=0):
        depth[0] += 1 - pops
        depth[1] = max(depth[1], depth[0])
        prog.append((op, arg, leaf))

    def walk(c):
        if isinstance(c, Support):
            ch.support_group(c.group)  # an unknown group is an error now, not at run time
            if c.group not in groups:
                groups.append(c.group)
            g = groups.index(c.group)
            push(OP_SUPPORT, g * 4 + 2 * int(c.all) + int(c.present))
        elif isinstance(c, Coordinate):
            k = _dof(ch, c.dof)
            if c.relative and not np.all(np.isfinite(ch.dof_range[k])):
                raise ConditionError(f"{c}: a relative neighbourhood needs a DOF with a range; "
                                     f"'{c.dof}' is unlimited")
            push(OP_COORD, k * 2 + int(c.ideal), leaf_base + len(leaves))
            leaves.append(c)
        elif isinstance(c, Elapsed):
            push(OP_ELAPSED, 0, leaf_base + len(leaves))
            leaves.append(c)
        elif isinstance(c, Not):
            walk(c.part)
            push(OP_NOT, 0, -1, pops=1)
        elif isinstance(c, All):
            if not c.parts:
                push(OP_TRUE)
            for p in c.parts:
                walk(p)
            if len(c.parts) > 1:
                push(OP_OR if isinstance(c, Any) else OP_AND, len(c.parts), -1, pops=len(c.parts))
        else:
            _condition(c)

    if c is None:
        push(OP_TRUE)
    else:
        walk(c)
    if depth[1] > MAX_STACK:
        raise ConditionError(f"condition nests too deeply (at most {MAX_STACK} operands at once): {c}")
    return prog, leaves


def _dof(ch, name) -> int:
    try:
        k = ch.dof_index(name)
    except (KeyError, ValueError, IndexError) as e:
        raise ConditionError(str(e)) from None
    if ch.jnt_type[ch.dof_jnt[k]] == 0:
        raise ConditionError(f"'{name}' is a DOF of the free root; conditions read joint DOFs")
    return k


def leaf_values(leaves, ch, env: dict, duration: np.ndarray, n: int) -> np.ndarray:
    """Per-instance numbers [n, L, 2] of the leaves: (centre, radius) or (at_least, at_most) in s."""
    out = np.zeros((n, len(leaves), 2))
    for j, c in enumerate(leaves):
        if isinstance(c, Coordinate):
            k = ch.dof_index(c.dof)
            scale = (ch.dof_range[k, 1] - ch.dof_range[k, 0]) if c.relative else 1.0
            out[:, j, 0] = 0.0 if c.ideal else c.near(env)
            out[:, j, 1] = c.within(env) * scale
        else:
            scale = duration if c.relative else 1.0
            out[:, j, 0] = c.at_least(env) * scale
            out[:, j, 1] = c.at_most(env) * scale
    return out


# ---------------------------------------------------------------------- static reasoning


def facts(c: Condition | None) -> list[Condition]:
    """Leaves that must hold whenever c holds (the conjuncts of an All, or c itself if a leaf)."""
    if c is None or isinstance(c, (Any, Not)):
        return []
    if isinstance(c, All):
        return [f for p in c.parts for f in facts(p)]
    return [c]


def contradiction(a: Condition | None, b: Condition | None, ch, env_a: dict, env_b: dict) -> str | None:
    """Why conditions a and b can never hold together (checked with the given parameter values), or
    None. Without a character (ch None) groups and DOFs are compared by name only."""
    for x in facts(a):
        for y in facts(b):
            why = _contradict(x, y, ch, env_a, env_b)
            if why:
                return why
    return None


def _contradict(x, y, ch, ex, ey):
    if isinstance(x, Support) and isinstance(y, Support) and x.present != y.present:
        pos, neg = (x, y) if x.present else (y, x)
        group = (lambda g: {g}) if ch is None else (lambda g: set(ch.support_group(g).tolist()))
        P, N = group(pos.group), group(neg.group)
        # "some/all of P touch" and "none of N touch" exclude each other when P's touching points must be in N
        if (not neg.all) and (P <= N if not pos.all else bool(P & N)):
            return f"{pos} but {neg}"
        if neg.all and pos.all and N <= P:
            return f"{pos} but {neg}"
    if isinstance(x, Coordinate) and isinstance(y, Coordinate) and not x.ideal and not y.ideal \
            and x.dof == y.dof:
        if (x.relative or y.relative) and ch is None:
            return None
        span = 0.0 if ch is None else np.diff(ch.dof_range[ch.dof_index(x.dof)])[0]
        cx, rx = np.asarray(x.near(ex)), np.asarray(x.within(ex)) * (span if x.relative else 1)
        cy, ry = np.asarray(y.near(ey)), np.asarray(y.within(ey)) * (span if y.relative else 1)
        if np.all(np.abs(cx - cy) > rx + ry):
            return f"{x} but {y}"
    return None


# ------------------------------------------------------------------------------- from TOML


def from_dict(d, where: str) -> Condition:
    """A condition from its TOML form:

    {support = "left_foot", present = true, all = false}
    {coordinate = "knee_flex_l", near = 0.5 | "ideal" | "expr", within = 0.05, relative = false}
    {elapsed = [at_least, at_most], relative = false}
    {all = [...]}, {any = [...]}, {not = {...}}
    """
    if not isinstance(d, dict):
        raise ConditionError(f"{where}: a condition is a table, got {d!r}")
    kinds = [k for k in ("support", "coordinate", "elapsed", "all", "any", "not") if k in d]
    if len(kinds) != 1:
        raise ConditionError(f"{where}: a condition has exactly one of support, coordinate, elapsed, all, "
                             f"any, not; got keys {sorted(d)}")
    kind = kinds[0]
    allowed = {"support": {"present", "all"}, "coordinate": {"near", "within", "relative"},
               "elapsed": {"relative"}}.get(kind, set()) | {kind}
    extra = sorted(set(d) - allowed)
    if extra:
        raise ConditionError(f"{where}: unknown key '{extra[0]}' in a {kind} condition "
                             f"(allowed: {', '.join(sorted(allowed))})")
    v = d[kind]
    try:
        if kind == "support":
            return Support(str(v), present=bool(d.get("present", True)), all=bool(d.get("all", False)))
        if kind == "coordinate":
            return Coordinate(str(v), near=d.get("near", "ideal"), within=d.get("within", 0.05),
                              relative=bool(d.get("relative", False)))
        if kind == "elapsed":
            if not isinstance(v, list) or len(v) != 2:
                raise ConditionError("elapsed = [at_least, at_most] (use inf for no upper bound)")
            return Elapsed(v[0], v[1], relative=bool(d.get("relative", False)))
        if kind == "not":
            return Not(from_dict(v, f"{where}.not"))
        if not isinstance(v, list) or not v:
            raise ConditionError(f"{kind} = [condition, ...] with at least one condition")
        parts = [from_dict(p, f"{where}.{kind}[{j}]") for j, p in enumerate(v)]
        return All(*parts) if kind == "all" else Any(*parts)
    except ConditionError as e:
        msg = str(e)
        raise ConditionError(msg if msg.startswith(where) else f"{where}: {msg}") from None
