"""Movements written as TOML files: ``wa.load_movement(path, library=None)``.

An elementary movement::

    name = "raise_arm"                  # default: the file's stem
    doc = "Raise the right arm forward."
    duration = "time"                   # nominal duration, s (number or expression)
    dofs = ["shoulder_flex_r"]          # default: the DOFs its keys drive and the limp ones
    limp = ["elbow_flex_r"]             # DOFs whose muscles it switches off (they go limp)
    swing = ["right_foot"]              # support groups it lifts (ElementaryMovement.swing)

    [params.angle]                      # type, domain, default, unit, doc (warpanim.params)
    type = "float"
    domain = [0.0, 3.0]
    default = 1.5
    unit = "rad"

    [[keys]]
    dof = "shoulder_flex_r"
    times = ["time / 2", "time"]        # s from the movement's start
    values = ["angle / 2", "angle"]     # absolute (rad or m); or
    # offsets = [0.2, 0.4]              # added to the DOF's value when the movement starts

    [conditions]                        # warpanim.conditions.from_dict
    initial = { support = "feet" }
    final = { elapsed = [1.0, inf], relative = true }

Expressions (warpanim.expr, never ``eval``) read the parameters, ``duration`` and, in key
values, ``current`` (the DOF's value at the start).

Key states may also be given as effector targets, posed by inverse kinematics (warpanim.ik)
from each instance's state when the movement starts::

    [[reach]]
    body = "hand_r"
    point = [0.0, 0.0, -0.08]           # in the body's frame, m (default its origin)
    times = ["time"]                    # s from the start
    positions = [["x", "y", "z"]]       # m; frame "character" (default): from the root, turned
    frame = "character"                 # with its heading; or "world"
    dofs = ["shoulder_flex_r", "shoulder_abd_r", "shoulder_rot_r", "elbow_flex_r"]  # what IK moves

The pose at each time becomes the keys of those DOFs.

A compound movement has ``[[track]]`` tables instead of keys::

    name = "greet"
    [[track]]
    parts = ["raise_arm", { movement = "nod", label = "nod", params = { depth = 0.2 }, gap = 0.1 }]
    [[track]]
    parts = ["squat"]
    [[sync]]
    kind = "start-start"                # or "start-end"
    a = "raise_arm"
    b = "squat"
    delay = 0.5                         # s after a starts (start-start) or ends (start-end)
    [merge]
    time = ["raise_arm.time", "squat.time"]
    [group]
    arms = ["wave_l", "wave_r"]

Parts name movements of ``library`` ({name: movement}) or TOML files beside this one
(``<name>.toml``, or a relative path).
"""

from __future__ import annotations

import pathlib
import tomllib

import numpy as np

from .compound import CompoundMovement, Part, StartEnd, StartStart
from .conditions import ConditionError, from_dict
from .expr import Expr, ExprError
from .movement import ElementaryMovement, MovementError
from .params import Param, ParamError


def _line(text: str, *needles: str) -> int | None:
    """Best-effort line (1-based) of the first line that holds every needle."""
    for n, s in enumerate(text.splitlines()):
        if all(x in s for x in needles):
            return n + 1
    return None


class _Where:
    """Error messages that name the file and, where it can be found, the line."""

    def __init__(self, path: pathlib.Path, text: str):
        self.path, self.text = path, text

    def error(self, message: str, *needles: str) -> MovementError:
        line = _line(self.text, *needles) if needles else None
        return MovementError(f"{self.path}{f':{line}' if line else ''}: {message}")


def load_movement(path, library: dict | None = None, character=None):
    """An ElementaryMovement or CompoundMovement from a TOML file. A compound's parts that cannot
    follow each other get connecting library movements inserted (warpanim.transitions), reasoned
    with ``character``'s support groups when given."""
    path = pathlib.Path(path)
    data, text = read_movement_file(path)
    return movement_from_dict(data, path, library, text, character)


def read_movement_file(path: pathlib.Path) -> tuple[dict, str]:
    """The parsed TOML of a movement file and its text (for line numbers in errors)."""
    if not path.is_file():
        raise MovementError(f"{path}: no such movement file")
    text = path.read_text()
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise MovementError(f"{path}: not valid TOML: {e}") from None


def movement_from_dict(data: dict, path, library: dict | None = None, text: str = "", character=None):
    """A movement from its parsed TOML form (a file's, or a table inline in a scene at ``path``)."""
    w = _Where(pathlib.Path(path), text)
    if "track" in data:
        return _compound(data, w, library or {}, character)
    return TomlMovement(data, w)


def _params(data, w) -> tuple:
    out = []
    for name, spec in data.get("params", {}).items():
        if not isinstance(spec, dict):
            raise w.error(f"[params.{name}] must be a table (type, domain, default, unit, doc)", name)
        extra = sorted(set(spec) - {"type", "domain", "default", "unit", "doc"})
        if extra:
            raise w.error(f"[params.{name}]: unknown key '{extra[0]}' (allowed: type, domain, default, unit, doc)",
                          extra[0])
        try:
            out.append(Param(name, spec.get("type", "float"), spec.get("domain"), spec.get("default"),
                             spec.get("unit", ""), spec.get("doc", "")))
        except ParamError as e:
            raise w.error(str(e), f"[params.{name}]") from None
    return tuple(out)


def _conditions(data, w, known: set[str]) -> dict:
    conds = data.get("conditions", {})
    extra = sorted(set(conds) - {"initial", "intermediate", "final"})
    if extra:
        raise w.error(f"[conditions]: unknown key '{extra[0]}' (allowed: initial, intermediate, final)", extra[0])
    out = {}
    for role, spec in conds.items():
        try:
            c = from_dict(spec, f"conditions.{role}")
        except (ConditionError, ExprError) as e:
            raise w.error(str(e), role) from None
        for leaf in c.leaves():
            for e in [getattr(leaf, a) for a in ("near", "within", "at_least", "at_most") if hasattr(leaf, a)]:
                if isinstance(e, Expr) and e.names - known:
                    raise w.error(f"conditions.{role}: unknown name '{sorted(e.names - known)[0]}' in {e!r} "
                                  f"(known: {', '.join(sorted(known))})", role)
        out[role] = c
    return out


class TomlMovement(ElementaryMovement):
    """An elementary movement read from a TOML file (see the module docstring)."""

    def __init__(self, data: dict, w: _Where):
        allowed = {"name", "doc", "duration", "dofs", "limp", "swing", "params", "keys", "reach", "conditions"}
        extra = sorted(set(data) - allowed)
        if extra:
            raise w.error(f"unknown key '{extra[0]}' (allowed: {', '.join(sorted(allowed))})", extra[0])
        self.source = str(w.path)
        self.name = str(data.get("name", w.path.stem))
        self.doc = str(data.get("doc", ""))
        self.params = _params(data, w)
        names = {p.name for p in self.params}
        try:
            self._duration = Expr(data.get("duration", 1.0))
        except ExprError as e:
            raise w.error(f"duration: {e}", "duration") from None
        if self._duration.names - names:
            raise w.error(f"duration: unknown name '{sorted(self._duration.names - names)[0]}' "
                          f"(parameters: {', '.join(sorted(names)) or 'none'})", "duration")
        self._keys = []
        for j, k in enumerate(data.get("keys", [])):
            self._keys.append(self._key(j, k, w, names | {"duration"}))
        self._reach = [self._reach_entry(j, r, w, names | {"duration"}) for j, r in enumerate(data.get("reach", []))]
        limp = data.get("limp", [])
        if not isinstance(limp, list) or not all(isinstance(d, str) for d in limp):
            raise w.error("limp must be a list of DOF names", "limp")
        self.limp = tuple(dict.fromkeys(limp))
        swing = data.get("swing", [])
        if not isinstance(swing, list) or not all(isinstance(g, str) for g in swing):
            raise w.error("swing must be a list of support group names (the character's groups file)", "swing")
        self.swing = tuple(dict.fromkeys(swing))
        if not self._keys and not self._reach and not self.limp:
            raise w.error("an elementary movement needs [[keys]], [[reach]] or limp (or [[track]] for a compound)")
        driven = [k[0] for k in self._keys] + [d for r in self._reach for d in r[4]]
        both = [d for d in driven if d in self.limp]
        if both:
            raise w.error(f"'{both[0]}' is both keyed and limp", f'"{both[0]}"')
        self.dofs = tuple(data.get("dofs", dict.fromkeys(driven + list(self.limp))))
        for dof in driven + list(self.limp):
            if dof not in self.dofs:
                raise w.error(f"'{dof}' is keyed or limp but not among dofs = {list(self.dofs)}", f'"{dof}"')
        dup = [d for d in dict.fromkeys(driven) if driven.count(d) > 1]
        if dup:
            raise w.error(f"'{dup[0]}' is driven twice ([[keys]] and [[reach]] entries own distinct DOFs)",
                          f'"{dup[0]}"')
        conds = _conditions(data, w, names | {"duration"})
        self.initial, self.intermediate = conds.get("initial"), conds.get("intermediate")
        self.final = conds.get("final")
        self._where = w

    def _key(self, j, k, w, known):
        where = f"keys[{j}]"
        if not isinstance(k, dict) or "dof" not in k or "times" not in k:
            raise w.error(f"{where}: a [[keys]] entry needs dof and times, and values or offsets")
        extra = sorted(set(k) - {"dof", "times", "values", "offsets"})
        if extra:
            raise w.error(f"{where}: unknown key '{extra[0]}' (allowed: dof, times, values, offsets)", extra[0])
        if ("values" in k) == ("offsets" in k):
            raise w.error(f"{where}: give exactly one of values (absolute) or offsets (from the current value)",
                          f'"{k["dof"]}"')
        offset = "offsets" in k
        vals = k["offsets" if offset else "values"]
        times = k["times"]
        if not isinstance(times, list) or not isinstance(vals, list) or len(times) != len(vals) or not times:
            raise w.error(f"{where}: times and {'offsets' if offset else 'values'} must be lists of the same "
                          "length, at least one", f'"{k["dof"]}"')
        try:
            te = [Expr(x) for x in times]
            ve = [Expr(x) for x in vals]
        except ExprError as e:
            raise w.error(f"{where}: {e}", f'"{k["dof"]}"') from None
        for e in te + ve:
            bad = e.names - known - ({"current"} if e in ve else set())
            if bad:
                raise w.error(f"{where}: unknown name '{sorted(bad)[0]}' in {e!r} (known: "
                              f"{', '.join(sorted(known | {'current'}))})", str(e.source))
        return str(k["dof"]), te, ve, offset

    def _reach_entry(self, j, r, w, known):
        """A [[reach]] entry: body, times, positions (x, y, z expressions each), point, frame, dofs."""
        where = f"reach[{j}]"
        allowed = {"body", "times", "positions", "point", "frame", "dofs"}
        if not isinstance(r, dict) or not {"body", "times", "positions", "dofs"} <= set(r):
            raise w.error(f"{where}: a [[reach]] entry needs body, times, positions and dofs (the DOFs the IK "
                          "may move)", "[[reach]]")
        extra = sorted(set(r) - allowed)
        if extra:
            raise w.error(f"{where}: unknown key '{extra[0]}' (allowed: {', '.join(sorted(allowed))})", extra[0])
        times, pos = r["times"], r["positions"]
        if not (isinstance(times, list) and isinstance(pos, list) and len(times) == len(pos) and times
                and all(isinstance(p, list) and len(p) == 3 for p in pos)):
            raise w.error(f"{where}: times and positions (one [x, y, z] each) must be lists of the same length",
                          "positions")
        frame = r.get("frame", "character")
        if frame not in ("character", "world"):
            raise w.error(f"{where}: frame must be \"character\" or \"world\", got {frame!r}", "frame")
        try:
            te = [Expr(x) for x in times]
            pe = [[Expr(c) for c in p] for p in pos]
        except ExprError as e:
            raise w.error(f"{where}: {e}", "positions") from None
        for e in te + [c for p in pe for c in p]:
            if e.names - known:
                raise w.error(f"{where}: unknown name '{sorted(e.names - known)[0]}' in {e!r} (known: "
                              f"{', '.join(sorted(known))})", str(e.source))
        point = np.asarray(r.get("point", [0.0, 0.0, 0.0]), float).reshape(3)
        return str(r["body"]), te, pe, point, tuple(str(d) for d in r["dofs"]), frame

    def check(self, ch):
        try:
            super().check(ch)
            for body, *_ in self._reach:
                if body not in ch.body_names:
                    raise MovementError(f"movement '{self.name}': reach: '{body}' is not a body of '{ch.name}' "
                                        f"(bodies: {', '.join(ch.body_names)})")
        except MovementError as e:
            raise self._where.error(str(e)) from None

    def duration(self, params):
        n = len(next(iter(params.values()))) if params else 1
        return np.broadcast_to(np.asarray(self._duration(params), float), (n,)).copy()

    def keys(self, t, state, params):
        n = len(t)
        env = dict(params, duration=self.duration(params) if params else np.full(n, float(self._duration({}))))
        out = {}
        for j, (dof, te, ve, offset) in enumerate(self._keys):
            cur = state.p(dof)
            e = dict(env, current=cur)
            times = np.stack([np.broadcast_to(np.asarray(x(e), float), (n,)) for x in te], 1)
            vals = np.stack([np.broadcast_to(np.asarray(x(e), float), (n,)) for x in ve], 1)
            if offset:
                vals = vals + cur[:, None]
            bad = ~((times[:, 0] > 0) & np.all(np.diff(times, axis=1) > 0, axis=1) & np.isfinite(vals).all(1))
            if bad.any():
                r = int(np.argmax(bad))
                raise self._where.error(f"keys[{j}] ('{dof}'): times must be > 0 and increasing and values finite; "
                                        f"for the parameters of instance row {r} they are {times[r].tolist()} -> "
                                        f"{vals[r].tolist()}", f'"{dof}"')
            out[dof] = (times, vals)
        for body, te, pe, point, dofs, frame in self._reach:
            out.update(self._reach_keys(state, env, body, te, pe, point, dofs, frame))
        return out

    def _reach_keys(self, state, env, body, te, pe, point, dofs, frame):
        """Keys for the DOFs of one [[reach]]: the pose that brings the body's point to each
        position in turn, by inverse kinematics from the state at the start (warpanim.ik)."""
        from . import ik
        from .rotations import about_z, heading, qrot
        n = len(state.q)
        ev = lambda x: np.broadcast_to(np.asarray(x(env), float), (n,))  # noqa: E731
        times = np.stack([ev(x) for x in te], 1)
        pos = np.stack([np.stack([ev(c) for c in p], 1) for p in pe], 1)  # [n, K, 3]
        ch = state.character
        if frame == "character" and ch.free_root:  # from the root, turned with its heading
            pos = state.q[:, None, :3].astype(float) + qrot(about_z(heading(state.q[:, 3:7]))[:, None], pos)
        q = state.q.astype(float)
        cols = [ch.qpos_column(d) for d in dofs]
        vals = np.zeros((n, len(pe), len(dofs)))
        for k in range(len(pe)):
            q = ik.solve(ch, [ik.Target(body, pos[:, k], point=tuple(point))], q0=q, dofs=dofs).q.astype(float)
            vals[:, k] = q[:, cols]
        return {d: (times, vals[:, :, c]) for c, d in enumerate(dofs)}


def _compound(data, w, library, character=None):
    allowed = {"name", "doc", "track", "sync", "merge", "group", "params"}
    extra = sorted(set(data) - allowed)
    if extra:
        raise w.error(f"unknown key '{extra[0]}' in a compound movement (allowed: {', '.join(sorted(allowed))})",
                      extra[0])

    def resolve(ref):
        if ref in library:
            return library[ref]
        for p in (w.path.parent / ref, w.path.parent / f"{ref}.toml"):
            if p.is_file():
                return load_movement(p, library, character)
        raise w.error(f"part '{ref}' is neither a library movement nor a file beside this one", f'"{ref}"')

    tracks = []
    for j, tr in enumerate(data["track"]):
        parts = tr.get("parts") if isinstance(tr, dict) else None
        if not isinstance(parts, list) or not parts:
            raise w.error(f"track[{j}]: parts = [movement, ...] with at least one part", "[[track]]")
        items = []
        for p in parts:
            if isinstance(p, str):
                items.append(Part(resolve(p)))
            elif isinstance(p, dict) and "movement" in p:
                extra = sorted(set(p) - {"movement", "label", "params", "gap"})
                if extra:
                    raise w.error(f"track[{j}]: unknown key '{extra[0]}' in a part (allowed: movement, label, "
                                  "params, gap)", extra[0])
                items.append(Part(resolve(p["movement"]), p.get("label"), p.get("params", {}), p.get("gap", 0.0)))
            else:
                raise w.error(f"track[{j}]: a part is a movement name or {{movement = ..., label, params, gap}}",
                              "[[track]]")
        tracks.append(items)
    syncs = []
    for s in data.get("sync", []):
        kind = s.get("kind")
        if kind not in ("start-start", "start-end") or "a" not in s or "b" not in s:
            raise w.error("[[sync]] needs kind = \"start-start\" or \"start-end\", a and b", "kind")
        cls = StartStart if kind == "start-start" else StartEnd
        syncs.append(cls(s["a"], s["b"], float(s.get("delay", 0.0))))
    try:
        return CompoundMovement(str(data.get("name", w.path.stem)), tracks, syncs, merge=data.get("merge"),
                                group=data.get("group"), defaults=data.get("params"), doc=str(data.get("doc", "")),
                                library=library, character=character)
    except (MovementError, ParamError) as e:
        raise w.error(str(e)) from None
