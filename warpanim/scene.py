"""Scene files: ``wa.load_scene(path)`` reads a TOML scene, checking every key; ``wa.run(scene)``
simulates it. Every key is documented in docs/scenes.md.

    version = 1
    [simulation]                          dt, duration, fps, gravity, tick
    [environment]                         ground, ground_z, friction, stiffness, damping; [[environment.box]]
    [[characters]]                        name, model, count, placement, [characters.variation], [characters.script]
    [[push]]                              characters, body, at, duration, force, direction, seed
    [output]                              usd, npz, bvh, bvh_instance, video

``validate(path)`` returns every problem as "file:line: key: what is wrong (what is allowed)";
``load_scene`` raises SceneError with all of them.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re
import tomllib

import numpy as np

from .rotations import about_y, about_z, qmul
from .suggest import did_you_mean

VERSION = 1


class SceneError(ValueError):
    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


@dataclasses.dataclass
class CharacterGroup:
    name: str
    model: str  # built-in name or resolved MJCF path
    character: object  # the model as loaded (Character), before variation
    count: int
    offsets: np.ndarray  # [count, 3] root positions added to the rest pose, m
    heading: np.ndarray  # [count] yaw, rad
    variation: dict  # body_scale / mass_scale / strength_scale -> [count] or None
    movement: object | None
    params: dict  # movement parameter -> [count] values


@dataclasses.dataclass
class Push:
    group: str
    body: str
    at: float | np.ndarray  # s, or [count] (a sweep)
    duration: float | np.ndarray  # s, or [count]
    force: np.ndarray  # [count, 3] N, world


@dataclasses.dataclass
class Scene:
    path: pathlib.Path
    name: str
    dt: float
    duration: float
    fps: float
    gravity: np.ndarray
    tick: float | None
    contact: object  # ContactParams
    groups: list
    pushes: list
    outputs: dict
    sweep: dict | None = None  # the [sweep] table, checked (warpanim/sweep_spec.py)


class _Checker:
    """Collects problems, each with the file, the best-effort line and the key."""

    def __init__(self, path: pathlib.Path, text: str, seed: int = 0):
        self.path, self.lines, self.problems, self.seed_offset = path, text.splitlines(), [], int(seed)

    def seed(self, d, key) -> int:
        """A table's seed (default 0) plus the run's seed offset (``warpanim run --seed``)."""
        return self.number(d, "seed", key, 0, lo=0, integer=True) + self.seed_offset

    def line(self, key: str) -> int | None:
        """The line of a key such as "characters[1].variation.body_scale": after the header of
        its table (the second [[characters]]), the first line that sets its last part, else the
        nearest enclosing part."""
        parts = [re.sub(r"\[\d+\]$", "", x) for x in key.split(".")]
        m = re.match(r"(\w+)\[(\d+)\]", key)
        start = 0
        if m:  # the (i+1)-th [[table]] header
            heads = [n for n, s in enumerate(self.lines) if s.strip() == f"[[{m.group(1)}]]"]
            start = heads[int(m.group(2))] if int(m.group(2)) < len(heads) else 0
        elif len(parts) > 1:
            heads = [n for n, s in enumerate(self.lines) if s.strip() == f"[{parts[0]}]"]
            start = heads[0] if heads else 0
        for part in reversed(parts[1:] if len(parts) > 1 else parts):
            for n in range(start, len(self.lines)):
                t = self.lines[n].strip()
                if re.match(rf"{re.escape(part)}\s*=", t) or t in (f"[{part}]", f"[[{part}]]") or \
                        t.endswith(f".{part}]"):
                    return n + 1
        return start + 1 if start or m else None

    def add(self, key: str, message: str):
        ln = self.line(key)
        self.problems.append(f"{self.path}{f':{ln}' if ln else ''}: {key}: {message}")

    def table(self, d, key: str, allowed: set[str]) -> dict:
        if not isinstance(d, dict):
            self.add(key, f"must be a table, got {d!r}")
            return {}
        for k in d:
            if k not in allowed:
                self.add(f"{key}.{k}" if key else k, f"unknown key{did_you_mean(k, sorted(allowed))}")
        return d

    def number(self, d, k, key, default=None, lo=None, hi=None, lo_open=False, integer=False):
        v = d.get(k, default)
        full = f"{key}.{k}" if key else k
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
        if integer:
            ok = ok and float(v).is_integer()
        if ok and lo is not None and (v < lo or (lo_open and v == lo)):
            ok = False
        if ok and hi is not None and v > hi:
            ok = False
        if not ok:
            rng = f"{'an integer' if integer else 'a number'}" + (
                f" {'>' if lo_open else '>='} {lo:g}" if lo is not None else "") + (f", <= {hi:g}" if hi is not None else "")
            self.add(full, f"must be {rng}, got {v!r}")
            return default if default is not None else (lo if lo is not None else 0)
        return int(v) if integer else float(v)

    def flag(self, d, k, key, default: bool) -> bool:
        v = d.get(k, default)
        if not isinstance(v, bool):
            self.add(f"{key}.{k}" if key else k, f"must be true or false, got {v!r}")
            return default
        return v

    def vector(self, d, k, key, n, default=None):
        v = d.get(k, default)
        full = f"{key}.{k}" if key else k
        if not (isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              for x in v)):
            self.add(full, f"must be a list of {n} numbers, got {v!r}")
            return np.zeros(n) if default is None else np.asarray(default, float)
        return np.asarray(v, float)


def _values(c: _Checker, spec, key: str, n: int, lo=None, hi=None):
    """Per-instance values [n] from a number, a list of n numbers, or {uniform | normal |
    linspace = [a, b], seed = s}."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        out = np.full(n, float(spec))
    elif isinstance(spec, list):
        if len(spec) != n or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in spec):
            c.add(key, f"a list gives one number per instance: {n} numbers, got {len(spec)} items")
            return None
        out = np.asarray(spec, float)
    elif isinstance(spec, dict):
        kinds = [k for k in ("uniform", "normal", "linspace") if k in spec]
        c.table(spec, key, {"uniform", "normal", "linspace", "seed"})
        if len(kinds) != 1:
            c.add(key, "a distribution is one of {uniform = [lo, hi]}, {normal = [mean, sd]}, {linspace = [a, b]}")
            return None
        kind, ab = kinds[0], spec[kinds[0]]
        if not (isinstance(ab, list) and len(ab) == 2 and all(isinstance(x, (int, float)) for x in ab)):
            c.add(f"{key}.{kind}", f"must be a list of 2 numbers, got {ab!r}")
            return None
        rng = np.random.default_rng(c.seed(spec, key))
        out = {"uniform": lambda: rng.uniform(ab[0], ab[1], n), "normal": lambda: rng.normal(ab[0], ab[1], n),
               "linspace": lambda: np.linspace(ab[0], ab[1], n)}[kind]()
    else:
        c.add(key, f"must be a number, a list of {n} numbers or a distribution table, got {spec!r}")
        return None
    if (lo is not None and np.any(out <= lo)) or (hi is not None and np.any(out > hi)):
        c.add(key, f"values must lie in ({lo:g}, {hi:g}], got {out.min():.4g}..{out.max():.4g}")
        return None
    return out


def _placement(c: _Checker, spec, key: str, n: int):
    """Root offsets [n, 3] and headings [n] (rad) from "grid" or a placement table."""
    spec = {"kind": spec} if isinstance(spec, str) else spec
    c.table(spec, key, {"kind", "spacing", "origin", "min", "max", "seed", "heading"})
    kind = spec.get("kind", "grid")
    heading = spec.get("heading", 0.0)
    rng = np.random.default_rng(c.seed(spec, key))
    if kind == "grid":
        spacing = c.number(spec, "spacing", key, 1.5, lo=0, lo_open=True)
        origin = c.vector(spec, "origin", key, 2, [0.0, 0.0])
        cols = int(np.ceil(np.sqrt(n)))
        idx = np.arange(n)
        xy = origin + spacing * np.stack([idx % cols, idx // cols], 1) - spacing * (cols - 1) / 2 * np.array([1, 0])
    elif kind == "random":
        lo, hi = c.vector(spec, "min", key, 2, [-5.0, -5.0]), c.vector(spec, "max", key, 2, [5.0, 5.0])
        if np.any(hi <= lo):
            c.add(f"{key}.max", "must exceed min in both coordinates")
            hi = np.maximum(hi, lo)
        xy = rng.uniform(lo, hi, (n, 2))
    else:
        c.add(f"{key}.kind", f"must be \"grid\" or \"random\", got {kind!r}")
        xy = np.zeros((n, 2))
    if heading == "random":
        yaw = rng.uniform(-np.pi, np.pi, n)
    elif isinstance(heading, (int, float)) and not isinstance(heading, bool):
        yaw = np.full(n, np.radians(heading))
    else:
        c.add(f"{key}.heading", f"must be an angle in degrees or \"random\", got {heading!r}")
        yaw = np.zeros(n)
    return np.hstack([xy, np.zeros((n, 1))]), yaw


def validate(path) -> list[str]:
    """Every problem of a scene file (empty when it is valid)."""
    try:
        load_scene(path)
    except SceneError as e:
        return e.problems
    return []


def load_scene(path, instances: int | None = None, seed: int = 0) -> Scene:
    """A checked Scene; SceneError lists every problem. instances: every group's count instead
    of the file's; seed: added to every seed in the file (another draw of the same scene)."""
    if instances is not None and int(instances) < 1:
        raise SceneError([f"instances must be >= 1, got {instances}"])
    return _load(pathlib.Path(path), instances, seed)


def _load(path: pathlib.Path, instances, seed) -> Scene:
    from .character import CharacterError, load_character
    from .compound import as_compound
    from .movement import MovementError
    from .params import ParamError
    from .simulation import ContactParams

    if not path.is_file():
        raise SceneError([f"{path}: no such scene file"])
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError([f"{path}: not valid TOML: {e}"]) from None
    c = _Checker(path, text, seed)
    c.table(data, "", {"version", "name", "simulation", "environment", "characters", "push", "output", "sweep"})
    if data.get("version") != VERSION:
        c.add("version", f"must be {VERSION} (the scene format this warpanim reads), got {data.get('version')!r}")
    sim = c.table(data.get("simulation", {}), "simulation", {"dt", "duration", "fps", "gravity", "tick"})
    dt = c.number(sim, "dt", "simulation", 1e-3, lo=0, lo_open=True, hi=0.01)
    duration = c.number(sim, "duration", "simulation", 5.0, lo=0, lo_open=True)
    fps = c.number(sim, "fps", "simulation", 30.0, lo=0, lo_open=True, hi=1.0 / dt)
    gravity = c.vector(sim, "gravity", "simulation", 3, [0.0, 0.0, -9.81])
    tick = c.number(sim, "tick", "simulation", lo=dt) if "tick" in sim else None

    env = c.table(data.get("environment", {}), "environment",
                  {"ground", "ground_z", "friction", "stiffness", "damping", "implicit_damping", "box", "steps",
                   "ramp"})
    contact = ContactParams()
    contact.ground = c.flag(env, "ground", "environment", contact.ground)
    contact.ground_z = c.number(env, "ground_z", "environment", 0.0)
    contact.friction = c.number(env, "friction", "environment", contact.friction, lo=0)
    contact.stiffness = c.number(env, "stiffness", "environment", contact.stiffness, lo=0, lo_open=True)
    contact.damping = c.number(env, "damping", "environment", contact.damping, lo=0)
    contact.implicit_damping = c.flag(env, "implicit_damping", "environment", contact.implicit_damping)
    for j, box in enumerate(env.get("box", [])):
        key = f"environment.box[{j}]"
        box = c.table(box, key, {"center", "size", "yaw"})
        size = c.vector(box, "size", key, 3, [1.0, 1.0, 1.0])
        if np.any(size <= 0):
            c.add(f"{key}.size", "every size must be > 0 (m, full extents)")
        yaw = np.radians(c.number(box, "yaw", key, 0.0))
        contact.boxes.append((c.vector(box, "center", key, 3), np.abs(size) / 2, tuple(about_z(yaw))))

    for j, st in enumerate(env.get("steps", [])):
        key = f"environment.steps[{j}]"
        st = c.table(st, key, {"start", "yaw", "count", "rise", "run", "width"})
        start, yaw = c.vector(st, "start", key, 2, [0.0, 0.0]), np.radians(c.number(st, "yaw", key, 0.0))
        count = c.number(st, "count", key, 3, lo=1, integer=True)
        rise = c.number(st, "rise", key, 0.15, lo=0, lo_open=True)
        run = c.number(st, "run", key, 0.3, lo=0, lo_open=True)
        width = c.number(st, "width", key, 1.5, lo=0, lo_open=True)
        fwd = np.array([np.cos(yaw), np.sin(yaw)])
        for k in range(count):  # step k: a box from the ground to its tread, run long
            centre = np.r_[start + fwd * run * (k + 0.5), contact.ground_z + rise * (k + 1) / 2]
            contact.boxes.append((centre, np.array([run / 2, width / 2, rise * (k + 1) / 2]), tuple(about_z(yaw))))
    for j, ra in enumerate(env.get("ramp", [])):
        key = f"environment.ramp[{j}]"
        ra = c.table(ra, key, {"start", "yaw", "length", "width", "angle"})
        start, yaw = c.vector(ra, "start", key, 2, [0.0, 0.0]), np.radians(c.number(ra, "yaw", key, 0.0))
        length = c.number(ra, "length", key, 3.0, lo=0, lo_open=True)
        width = c.number(ra, "width", key, 1.5, lo=0, lo_open=True)
        angle = np.radians(c.number(ra, "angle", key, 10.0, lo=0, lo_open=True, hi=45))
        thick = 0.2
        fwd = np.array([np.cos(yaw), np.sin(yaw)])
        # a slab tilted up by `angle` about the ramp's lateral axis, its top surface rising from
        # the ground at `start` to length sin(angle) at the far end
        mid = length / 2
        centre = np.r_[start + fwd * mid * np.cos(angle) + fwd * thick / 2 * np.sin(angle),
                       contact.ground_z + mid * np.sin(angle) - thick / 2 * np.cos(angle)]
        contact.boxes.append((centre, np.array([length / 2, width / 2, thick / 2]),
                              tuple(qmul(about_z(yaw), about_y(-angle)))))

    groups, names = [], set()
    chars = data.get("characters")
    if not isinstance(chars, list) or not chars:
        c.add("characters", "a scene needs at least one [[characters]] table")
        chars = []
    for j, g in enumerate(chars):
        key = f"characters[{j}]"
        g = c.table(g, key, {"name", "model", "count", "placement", "variation", "script"})
        name = str(g.get("name", f"group{j}"))
        if name in names:
            c.add(f"{key}.name", f"'{name}' names two groups")
        names.add(name)
        model = g.get("model", "humanoid")
        model_path = model if model == "humanoid" else str((path.parent / model).resolve())
        ch = None
        try:
            ch = load_character(model_path)
        except CharacterError as e:
            c.add(f"{key}.model", str(e))
        count = c.number(g, "count", key, 1, lo=1, integer=True) if instances is None else int(instances)
        offsets, heading = _placement(c, g.get("placement", "grid"), f"{key}.placement", count)
        var = c.table(g.get("variation", {}), f"{key}.variation", {"body_scale", "mass_scale", "strength_scale"})
        variation = {k: _values(c, v, f"{key}.variation.{k}", count, lo=0, hi=10) for k, v in var.items()}
        script = c.table(g.get("script", {}), f"{key}.script", {"movement", "inline", "params"})
        movement, params = None, {}
        if "movement" in script and "inline" in script:
            c.add(f"{key}.script", "give movement (a file or library name) or inline (a movement table), not both")
        if "movement" in script or "inline" in script:
            try:
                movement = _script_movement(script, path, f"{key}.script", ch)
                if ch is not None:
                    for node in as_compound(movement).nodes:
                        node.movement.check(ch)
            except (MovementError, ParamError) as e:
                c.add(f"{key}.script.{'inline' if 'inline' in script else 'movement'}", str(e))
        ps = script.get("params", {})
        if ps and movement is None:
            c.add(f"{key}.script.params", "parameters need a movement")
        elif movement is not None:
            known = as_compound(movement).param_dict
            for pname, spec in c.table(ps, f"{key}.script.params", set(known)).items():
                if pname not in known:
                    continue
                p = known[pname]
                v = spec if isinstance(spec, (str, bool)) or (p.type == "vector" and isinstance(spec, list)) \
                    else _values(c, spec, f"{key}.script.params.{pname}", count)
                try:
                    params[pname] = p.resolve(v, count)
                except ParamError as e:
                    c.add(f"{key}.script.params.{pname}", str(e))
        groups.append(CharacterGroup(name, model_path, ch, count, offsets, heading, variation, movement, params))

    pushes = []
    for j, pu in enumerate(data.get("push", [])):
        key = f"push[{j}]"
        pu = c.table(pu, key, {"characters", "body", "at", "duration", "force", "direction", "seed"})
        target = pu.get("characters", groups[0].name if groups else "")
        grp = next((g for g in groups if g.name == target), None)
        if grp is None:
            c.add(f"{key}.characters", f"names no character group (groups: {', '.join(names) or 'none'})")
            continue
        body = str(pu.get("body", "torso"))
        if grp.character is not None and body not in grp.character.body_names:
            c.add(f"{key}.body", f"'{body}' is not a body of '{grp.model}' "
                  f"(bodies: {', '.join(grp.character.body_names)})")
        force = c.number(pu, "force", key, 100.0, lo=0)
        d = pu.get("direction", [1.0, 0.0, 0.0])
        if d == "random":
            a = np.random.default_rng(c.seed(pu, key)).uniform(-np.pi, np.pi, grp.count)
            dirs = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], 1)
        else:
            v = c.vector(pu, "direction", key, 3, [1.0, 0.0, 0.0])
            if not np.linalg.norm(v) > 0:
                c.add(f"{key}.direction", "must be a non-zero vector or \"random\"")
                v = np.array([1.0, 0, 0])
            dirs = np.tile(v / np.linalg.norm(v), (grp.count, 1))
        pushes.append(Push(grp.name, body, c.number(pu, "at", key, 1.0, lo=0),
                           c.number(pu, "duration", key, 0.2, lo=0, lo_open=True), force * dirs))

    out = c.table(data.get("output", {}), "output", {"usd", "npz", "bvh", "bvh_instance", "video"})
    outputs = {}
    for k in ("usd", "npz", "bvh", "video"):
        if k in out:
            v = out[k]
            allowed = {"usd": (".usd", ".usda", ".usdc"), "npz": (".npz",), "bvh": (".bvh",), "video": (".mp4",)}[k]
            if not isinstance(v, str) or not v.endswith(allowed):
                c.add(f"output.{k}", f"must be a file name ending in {' or '.join(allowed)}, got {v!r}")
            else:
                outputs[k] = (path.parent / v).resolve()
    if "bvh" in out:
        outputs["bvh_instance"] = c.number(out, "bvh_instance", "output", 0, lo=0, integer=True)
    sweep = data.get("sweep")
    if sweep is not None and not isinstance(sweep, dict):
        c.add("sweep", "must be a table (docs/sweeps.md)")
    elif sweep is not None and not c.problems:
        from .sweep_spec import SweepError, check_sweep, parse_sweep
        try:
            check_sweep(parse_sweep(sweep, "sweep"), groups, pushes)
        except SweepError as e:
            key, _, message = str(e).partition(": ")
            c.add(key, message)
    if c.problems:
        raise SceneError(c.problems)
    return Scene(path, str(data.get("name", path.stem)), dt, duration, fps, gravity, tick, contact, groups,
                 pushes, outputs, sweep)


def _script_movement(script: dict, scene_path: pathlib.Path, key: str, ch=None):
    """The movement of a script: a library name, a movement file beside the scene, or an inline
    movement table (the movement file format, as a TOML table); compounds reasoned with the
    group's character ch (transitions)."""
    from .motions import library
    from .movement import MovementError
    from .movement_file import load_movement, movement_from_dict
    lib = library()
    if "inline" in script:
        if not isinstance(script["inline"], dict):
            raise MovementError(f"{scene_path}: {key}.inline must be a table in the movement file format")
        return movement_from_dict(script["inline"], scene_path, lib, character=ch)
    ref = str(script["movement"])
    if ref in lib:
        return lib[ref]
    if not ref.endswith(".toml"):
        raise MovementError(f"no library movement '{ref}'" + did_you_mean(ref, lib, "library",
                                                                          extra="; or a .toml file beside the scene"))
    return load_movement(scene_path.parent / ref, lib, ch)
