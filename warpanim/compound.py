"""``CompoundMovement``: parallel tracks of sequences of movements, with synchronisation.

    walk_wave = wa.CompoundMovement("walk_and_wave",
        tracks=[[step_l, step_r, step_l], [wa.Part(wave, gap=0.2)]],
        sync=[wa.StartStart("step_l", "wave", delay=0.3)],
        merge={"time": ["step_l.time", "step_r.time"]})

A track is a sequence: each part starts when the one before it has ended (after its ``gap``,
s). ``StartStart(a, b, delay)``: b starts no sooner than ``delay`` s after a started;
``StartEnd(a, b, gap)``: b starts no sooner than ``gap`` s after a ended. A part starts once
every such constraint is met. Parts are elementary or compound movements (nesting); a
compound part starts with the first part of its first track and ends when all its tracks
have ended.

Parameters: part ``L``'s parameter ``p`` is the compound's ``L.p``; ``Part(m, params={p: v})``
fixes it instead. ``group={"arms": [L1, L2]}`` sets the equally named, equally typed
parameters of several parts together as ``arms.p``; ``merge={"time": ["a.time", "b.time"]}``
puts any equally typed parameters under one name (one alone: a new name for it; domain: the
intersection; default: the first's). ``defaults={"time": 0.8}`` changes a default. Every
parameter keeps a default.

Checked when built: two parts that drive the same DOF and are not ordered by the tracks and
syncs (error names both and the DOF); consecutive parts whose final and initial conditions
cannot both hold (error names both and the conditions). Given ``library`` (and ``character``,
whose support groups the conditions name), such a pair of elementary parts gets the shortest
connecting sequence of library movements inserted instead (warpanim.transitions), listed in
``transitions``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .conditions import contradiction
from .movement import ElementaryMovement, MovementError
from .params import Param, ParamError


@dataclasses.dataclass
class Part:
    """A movement in a track: its label (default: the movement's name), fixed parameter values,
    and the gap (s) after the previous part of its track."""

    movement: object
    label: str | None = None
    params: dict = dataclasses.field(default_factory=dict)
    gap: float = 0.0


@dataclasses.dataclass(frozen=True)
class StartStart:
    a: str
    b: str
    delay: float = 0.0


@dataclasses.dataclass(frozen=True)
class StartEnd:
    a: str
    b: str
    gap: float = 0.0


@dataclasses.dataclass
class Node:
    """An elementary movement of the flattened plan."""

    movement: ElementaryMovement
    path: str  # labels from the top compound, "track part / sub part"
    slot: int  # the device track it runs on
    fixed: dict  # parameter -> fixed value


class CompoundMovement:
    """See the module docstring. ``nodes``, ``after_end`` [(a, b, gap)], ``after_start``
    [(a, b, delay)] and ``ntracks`` are the flattened plan the scheduler runs."""

    def __init__(self, name: str, tracks, sync=(), merge=None, group=None, defaults=None, doc: str = "",
                 library: dict | None = None, character=None):
        self.name, self.doc = name, doc
        if not tracks or not all(isinstance(t, (list, tuple)) and t for t in tracks):
            raise MovementError(f"compound '{name}': tracks must be a list of non-empty lists of parts")
        self.tracks = [[p if isinstance(p, Part) else Part(p) for p in t] for t in tracks]
        self.character = character
        self.transitions = []  # (label before, label after, [inserted movement names])
        if library:
            self._insert_transitions(library)
        self._label_parts()
        self.sync = list(sync)
        self.nodes, self.after_end, self.after_start = [], [], []
        self._targets: dict[str, list] = {}
        self._params: dict[str, Param] = {}
        self.ntracks = 0
        entries, exits, first = {}, {}, {}
        for ti, track in enumerate(self.tracks):
            slot = self.ntracks
            self.ntracks += 1
            prev = None
            for part in track:
                e, x, f = self._add(part, slot)
                entries[part.label], exits[part.label], first[part.label] = e, x, f
                if prev is not None:
                    self.after_end += [(a, b, float(part.gap)) for a in exits[prev] for b in e]
                prev = part.label
        for s in self.sync:
            for lab in (s.a, s.b):
                if lab not in entries:
                    raise MovementError(f"compound '{name}': sync {s} names no part '{lab}' "
                                        f"(parts: {', '.join(entries)})")
            if isinstance(s, StartStart):
                self.after_start += [(first[s.a], b, float(s.delay)) for b in entries[s.b]]
            elif isinstance(s, StartEnd):
                self.after_end += [(a, b, float(s.gap)) for a in exits[s.a] for b in entries[s.b]]
            else:
                raise MovementError(f"compound '{name}': a sync is StartStart or StartEnd, got {s!r}")
        self._entries, self._exits, self._first = entries, exits, first
        self._group(group or {})
        self._merge(merge or {})
        for k, v in (defaults or {}).items():
            if k not in self._params:
                raise ParamError(f"compound '{name}': default for unknown parameter '{k}' "
                                 f"(parameters: {', '.join(self._params)})")
            p = self._params[k]
            self._params[k] = dataclasses.replace(p, default=v)
        self._check_order()
        self._check_dofs()
        self._check_compatible()

    # ---------------------------------------------------------------------------- building

    def _insert_transitions(self, library: dict):
        """Between consecutive elementary parts of a track that cannot follow each other, the
        shortest connecting sequence of library movements (warpanim.transitions)."""
        from .transitions import TransitionError, find_transition
        for ti, track in enumerate(self.tracks):
            out = [track[0]]
            for q in track[1:]:
                p = out[-1]
                if isinstance(p.movement, ElementaryMovement) and isinstance(q.movement, ElementaryMovement):
                    try:
                        names = find_transition(p.movement, q.movement, library, self.character,
                                                p.movement.env(p.params), q.movement.env(q.params))
                    except TransitionError as e:
                        raise TransitionError(f"compound '{self.name}', track {ti}: {e}") from None
                    if names:
                        out += [Part(library[n]) for n in names]
                        self.transitions.append((p.label or p.movement.name, q.label or q.movement.name, names))
                out.append(q)
            self.tracks[ti] = out

    def _label_parts(self):
        seen = {}
        for track in self.tracks:
            for p in track:
                if not isinstance(p.movement, (ElementaryMovement, CompoundMovement)):
                    raise MovementError(f"compound '{self.name}': a part is a movement, got {p.movement!r}")
                if p.label is None:
                    base = p.movement.name
                    seen[base] = seen.get(base, 0) + 1
                    p.label = base if seen[base] == 1 else f"{base}#{seen[base]}"
                elif p.label in seen:
                    raise MovementError(f"compound '{self.name}': two parts labelled '{p.label}'")
                else:
                    seen[p.label] = 1

    def _add(self, part: Part, slot: int):
        """Add a part's nodes; returns its entry nodes, exit nodes and start node."""
        m = part.movement
        if isinstance(m, ElementaryMovement):
            pd = m.param_dict
            for k, v in part.params.items():
                if k not in pd:
                    raise ParamError(f"compound '{self.name}': part '{part.label}' fixes unknown parameter "
                                     f"'{k}' (parameters of '{m.name}': {', '.join(pd) or 'none'})")
                pd[k].check(v, f"the value fixed in part '{part.label}'")
            i = len(self.nodes)
            self.nodes.append(Node(m, part.label, slot, dict(part.params)))
            for p in m.params:
                if p.name not in part.params:
                    self._interface(f"{part.label}.{p.name}", p, [(i, p.name)])
            return [i], [i], i
        base, slot0 = len(self.nodes), self.ntracks
        for k in part.params:
            if k not in m._params:
                raise ParamError(f"compound '{self.name}': part '{part.label}' fixes unknown parameter '{k}'")
        for n in m.nodes:
            s = slot if n.slot == 0 else slot0 + n.slot - 1
            self.nodes.append(Node(n.movement, f"{part.label}/{n.path}", s, dict(n.fixed)))
        self.ntracks += m.ntracks - 1
        for k, v in part.params.items():
            m._params[k].check(v, f"the value fixed in part '{part.label}'")
            for i, pn in m._targets[k]:
                self.nodes[base + i].fixed[pn] = v
        self.after_end += [(base + a, base + b, g) for a, b, g in m.after_end]
        self.after_start += [(base + a, base + b, g) for a, b, g in m.after_start]
        for k, p in m._params.items():
            if k not in part.params:
                self._interface(f"{part.label}.{k}", p, [(base + i, pn) for i, pn in m._targets[k]])
        entries = [base + i for lab in [t[0].label for t in m.tracks] for i in m._entries[lab]]
        exits = [base + i for lab in [t[-1].label for t in m.tracks] for i in m._exits[lab]]
        return entries, exits, base + m._first[m.tracks[0][0].label]

    def _interface(self, name, p: Param, targets):
        self._params[name] = dataclasses.replace(p, name=name)
        self._targets[name] = list(targets)

    def _combine(self, new: str, names: list[str], why: str):
        for k in names:
            if k not in self._params:
                raise ParamError(f"compound '{self.name}': {why} names unknown parameter '{k}' "
                                 f"(parameters: {', '.join(self._params)})")
        ps = [self._params[k] for k in names]
        for k, p in zip(names, ps):
            if p.type != ps[0].type or (p.type == "vector" and len(p.domain) != len(ps[0].domain)):
                raise ParamError(f"compound '{self.name}': {why} joins '{names[0]}' ({ps[0].type}) and "
                                 f"'{k}' ({p.type}); only parameters of one type can be joined")
        p0 = ps[0]
        if p0.type in ("float", "int"):
            dom = (max(p.domain[0] for p in ps), min(p.domain[1] for p in ps))
        elif p0.type == "vector":
            dom = tuple((max(p.domain[c][0] for p in ps), min(p.domain[c][1] for p in ps))
                        for c in range(len(p0.domain)))
        elif p0.type == "choice":
            dom = tuple(o for o in p0.domain if all(o in p.domain for p in ps))
        else:
            dom = None
        empty = (p0.type in ("float", "int") and dom[0] > dom[1]) or (p0.type == "choice" and not dom) or \
            (p0.type == "vector" and any(lo > hi for lo, hi in dom))
        if empty:
            raise ParamError(f"compound '{self.name}': {why}: the domains of {names} do not overlap")
        joined = None
        for p in ps:  # the first default that lies in the common domain
            try:
                joined = Param(new, p0.type, dom, p.default, p0.unit, p0.doc)
                break
            except ParamError:
                continue
        if joined is None:
            raise ParamError(f"compound '{self.name}': {why}: no default of {names} lies in their common "
                             "domain; give one with defaults=")
        targets = [t for k in names for t in self._targets.pop(k)]
        for k in names:
            del self._params[k]
        self._params[new], self._targets[new] = joined, targets

    def _group(self, group: dict):
        for gname, labels in group.items():
            for lab in labels:
                if not any(p.label == lab for t in self.tracks for p in t):
                    raise MovementError(f"compound '{self.name}': group '{gname}' names no part '{lab}'")
            shared = None
            for lab in labels:
                mine = {k[len(lab) + 1:] for k in self._params if k.startswith(lab + ".")}
                shared = mine if shared is None else shared & mine
            if not shared:
                raise ParamError(f"compound '{self.name}': the parts of group '{gname}' share no parameter name")
            for pn in sorted(shared):
                self._combine(f"{gname}.{pn}", [f"{lab}.{pn}" for lab in labels], f"group '{gname}'")

    def _merge(self, merge: dict):
        for new, names in merge.items():
            if not isinstance(names, (list, tuple)) or not names:
                raise ParamError(f"compound '{self.name}': merge '{new}' needs a list of parameters (one: a new "
                                 "name for it)")
            if new in self._params and new not in names:
                raise ParamError(f"compound '{self.name}': merge '{new}': the name is taken")
            self._combine(new, list(names), f"merge '{new}'")

    # ----------------------------------------------------------------------------- checks

    def _precedes(self):
        """before[a, b]: node a surely ends before node b starts."""
        n = len(self.nodes)
        succ = [[] for _ in range(n)]
        for a, b, _ in self.after_end + self.after_start:
            succ[a].append(b)
        reach = np.zeros((n, n), bool)
        for a in range(n):  # nodes reachable from a by any edges
            stack = list(succ[a])
            while stack:
                x = stack.pop()
                if not reach[a, x]:
                    reach[a, x] = True
                    stack += succ[x]
        before = np.zeros((n, n), bool)
        for a, b, _ in self.after_end:
            before[a, b] = True
            before[a] |= reach[b]
        return before, reach

    def _check_order(self):
        _, reach = self._precedes()
        cyc = np.nonzero(np.diag(reach))[0]
        if len(cyc):
            raise MovementError(f"compound '{self.name}': part '{self.nodes[cyc[0]].path}' would have to start "
                                "after itself (the tracks and syncs form a cycle)")

    def _check_dofs(self):
        before, _ = self._precedes()
        for a in range(len(self.nodes)):
            for b in range(a + 1, len(self.nodes)):
                common = [d for d in self.nodes[a].movement.dofs if d in self.nodes[b].movement.dofs]
                if common and not (before[a, b] or before[b, a]):
                    A, B = self.nodes[a], self.nodes[b]
                    raise MovementError(
                        f"compound '{self.name}': parts '{A.path}' and '{B.path}' both drive DOF '{common[0]}' "
                        "and may run at the same time; order them (a sequence or a start-end sync) or let "
                        "only one of them own the DOF")

    def node_defaults(self, i: int) -> dict:
        """Parameter values of node i with every interface parameter at its default."""
        node = self.nodes[i]
        vals = {p.name: p.default for p in node.movement.params}
        vals.update(node.fixed)
        for k, p in self._params.items():
            for j, pn in self._targets[k]:
                if j == i:
                    vals[pn] = p.default
        return vals

    def _check_compatible(self):
        for a, b, gap in self.after_end:
            if gap:
                continue
            A, B = self.nodes[a], self.nodes[b]
            ea, eb = self._env(a), self._env(b)
            for ca, cb in ((x, y) for x in (A.movement.final_condition, A.movement.intermediate)
                           for y in (B.movement.initial, B.movement.intermediate)):
                why = contradiction(ca, cb, self.character, ea, eb)
                if why:
                    raise MovementError(
                        f"compound '{self.name}': '{A.path}' cannot be followed by '{B.path}': when the first "
                        f"ends, {why.split(' but ')[0]}, but the second needs {why.split(' but ')[1]} to start; "
                        "put a movement between them that leads from one to the other")

    def _env(self, i):
        return self.nodes[i].movement.env(self.node_defaults(i))

    # ----------------------------------------------------------------------------- interface

    @property
    def params(self) -> tuple[Param, ...]:
        return tuple(self._params.values())

    @property
    def param_dict(self) -> dict[str, Param]:
        return dict(self._params)

    def node_params(self, values: dict[str, np.ndarray], n: int) -> list[dict[str, np.ndarray]]:
        """Per-node parameter arrays [n] from the compound's resolved parameter arrays."""
        out = []
        for i, node in enumerate(self.nodes):
            d = {p.name: p.resolve(node.fixed.get(p.name), n) for p in node.movement.params}
            out.append(d)
        for k, targets in self._targets.items():
            for i, pn in targets:
                out[i][pn] = values[k]
        return out

    def __repr__(self):
        return f"<CompoundMovement '{self.name}' {len(self.nodes)} movements on {self.ntracks} tracks>"


def as_compound(m) -> CompoundMovement:
    """A movement as a compound (an elementary one becomes a compound of one part, whose
    parameters keep their names)."""
    if isinstance(m, CompoundMovement):
        return m
    if not isinstance(m, ElementaryMovement):
        raise MovementError(f"expected a movement (ElementaryMovement or CompoundMovement), got {m!r}")
    c = CompoundMovement(m.name, [[m]], doc=m.doc)
    for p in m.params:
        c._params[p.name] = c._params.pop(f"{m.name}.{p.name}")
        c._params[p.name] = dataclasses.replace(c._params[p.name], name=p.name)
        c._targets[p.name] = c._targets.pop(f"{m.name}.{p.name}")
    return c
