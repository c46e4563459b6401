"""What a parameter sweep varies: ``SweepSpec``, read from a scene's ``[sweep]`` table or built
from the command line (``warpanim sweep SCENE --param KEY=SPEC``); see docs/sweeps.md.

    [sweep]
    group = "jumpers"          # the character group swept (default: the first)
    method = "lhs"             # "grid", "random" or "lhs" (Latin hypercube)
    samples = 1024             # variants, for random and lhs (grid: the product of the axes)
    seed = 0
    replicates = 1             # runs per variant, each with its own draw of the scene's randomness
    batch = 0                  # instances per batch; 0: as many as fit the device's memory
    [sweep.params]
    "params.depth" = { range = [0.1, 0.4], steps = 4 }     # a movement parameter
    "variation.strength_scale" = { range = [0.5, 2.0], log = true }
    "push.force" = { values = [0, 200, 350] }              # the group's first push; push[1].force ...
    "push.yaw" = { range = [0, 360] }                      # degrees: its horizontal direction

``design()`` lays out every row (variant x replicate), independent of how rows are batched,
so a row's result never depends on the batch it ran in.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re

import numpy as np

from .suggest import did_you_mean

METHODS = ("grid", "random", "lhs")
VARIATION = ("body_scale", "mass_scale", "strength_scale")
PUSH_FIELDS = {"force": "N, its magnitude", "yaw": "degrees, its horizontal direction from +X",
               "at": "s, its start", "duration": "s"}
AXIS_FORMS = ("params.<movement parameter>", "variation.body_scale", "variation.mass_scale",
              "variation.strength_scale", "push.force", "push.yaw", "push.at", "push.duration",
              "push[k].<field> for the group's k-th push")


class SweepError(ValueError):
    pass


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept quantity: ``values`` (a list) or ``range`` = (lo, hi) with ``steps`` (grid) and
    ``log`` (sample lo..hi on a log scale)."""

    key: str
    values: tuple | None = None
    range: tuple | None = None
    steps: int | None = None
    log: bool = False

    def grid(self) -> np.ndarray:
        if self.values is not None:
            return np.asarray(self.values)
        lo, hi = self.range
        return np.geomspace(lo, hi, self.steps) if self.log else np.linspace(lo, hi, self.steps)

    def at(self, u: np.ndarray) -> np.ndarray:
        """Values at quantiles u in [0, 1)."""
        if self.values is not None:
            return np.asarray(self.values)[np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)]
        lo, hi = self.range
        return np.exp(np.log(lo) + u * np.log(hi / lo)) if self.log else lo + u * (hi - lo)


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    axes: tuple
    method: str = "grid"
    samples: int = 64
    seed: int = 0
    replicates: int = 1
    group: str | None = None
    batch: int = 0

    @property
    def variants(self) -> int:
        return int(np.prod([len(a.grid()) for a in self.axes])) if self.method == "grid" else self.samples

    @property
    def rows(self) -> int:
        return self.variants * self.replicates

    def design(self) -> dict[str, np.ndarray]:
        """Every row, variant-major: "variant" [R], "replicate" [R] and one [R] column per axis."""
        V, A = self.variants, len(self.axes)
        if self.method == "grid":
            mesh = np.meshgrid(*[np.arange(len(a.grid())) for a in self.axes], indexing="ij")
            cols = [a.grid()[m.ravel()] for a, m in zip(self.axes, mesh)]
        else:
            rng = np.random.default_rng(self.seed)
            if self.method == "random":
                u = rng.random((V, A))
            else:  # Latin hypercube: one sample in each of V strata of every axis
                u = (np.stack([rng.permutation(V) for _ in range(A)], 1) + rng.random((V, A))) / V
            cols = [a.at(u[:, k]) for k, a in enumerate(self.axes)]
        out = {"variant": np.repeat(np.arange(V), self.replicates), "replicate": np.tile(np.arange(self.replicates), V)}
        for a, c in zip(self.axes, cols):
            out[a.key] = np.repeat(c, self.replicates)
        return out

    def to_dict(self) -> dict:
        return {"axes": [dataclasses.asdict(a) for a in self.axes], "method": self.method, "samples": self.samples,
                "seed": self.seed, "replicates": self.replicates, "group": self.group, "batch": self.batch}

    @classmethod
    def from_dict(cls, d: dict) -> "SweepSpec":
        axes = tuple(Axis(a["key"], tuple(a["values"]) if a["values"] is not None else None,
                          tuple(a["range"]) if a["range"] is not None else None, a["steps"], a["log"])
                     for a in d["axes"])
        return cls(axes, d["method"], d["samples"], d["seed"], d["replicates"], d["group"], d["batch"])

    def digest(self) -> str:
        """A hash of what the rows are (not of how they are batched)."""
        d = self.to_dict()
        d.pop("batch")
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def parse_axis(key: str, spec, where: str, method: str) -> Axis:
    """An Axis from its scene table {values | range, steps, log} or its command-line text
    ("a:b", "a:b:steps", "a,b,c"); SweepError says what is wrong and what is allowed."""
    if isinstance(spec, str):
        text = spec
        if ":" in text:
            parts = text.split(":")
            try:
                nums = [float(x) for x in parts]
            except ValueError:
                raise SweepError(f"{where}: '{text}' is not lo:hi or lo:hi:steps (numbers)") from None
            if len(nums) not in (2, 3):
                raise SweepError(f"{where}: '{text}' is not lo:hi or lo:hi:steps")
            spec = {"range": nums[:2]} | ({"steps": int(nums[2])} if len(nums) == 3 else {})
        else:
            vals = [v.strip() for v in text.split(",") if v.strip()]
            spec = {"values": [_number_or_text(v) for v in vals]}
    if not isinstance(spec, dict):
        raise SweepError(f"{where}: must be a table {{values = [...]}} or {{range = [lo, hi], steps = n}}, got {spec!r}")
    unknown = set(spec) - {"values", "range", "steps", "log"}
    if unknown:
        raise SweepError(f"{where}: unknown key '{sorted(unknown)[0]}' (allowed: values, range, steps, log)")
    if ("values" in spec) == ("range" in spec):
        raise SweepError(f"{where}: give either values = [...] or range = [lo, hi]")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise SweepError(f"{where}.log: must be true or false, got {log!r}")
    if "values" in spec:
        v = spec["values"]
        if not isinstance(v, list) or not v:
            raise SweepError(f"{where}.values: must be a non-empty list, got {v!r}")
        return Axis(key, tuple(v))
    r = spec["range"]
    if not (isinstance(r, list) and len(r) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                        and np.isfinite(x) for x in r) and r[0] <= r[1]):
        raise SweepError(f"{where}.range: must be [lo, hi] with lo <= hi, got {r!r}")
    if log and r[0] <= 0:
        raise SweepError(f"{where}: a log range needs lo > 0, got {r!r}")
    steps = spec.get("steps")
    if method == "grid" and steps is None:
        raise SweepError(f"{where}: a grid needs steps = n with a range (or give values = [...])")
    if steps is not None and not (isinstance(steps, int) and not isinstance(steps, bool) and steps >= 1):
        raise SweepError(f"{where}.steps: must be an integer >= 1, got {steps!r}")
    return Axis(key, None, (float(r[0]), float(r[1])), steps, log)


def _number_or_text(v: str):
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    try:
        return int(v) if re.fullmatch(r"[+-]?\d+", v) else float(v)
    except ValueError:
        return v


PUSH_KEY = r"push(?:\[(\d+)\])?\.(\w+)"


def push_key(key: str) -> tuple[int, str]:
    """("push[2].force") -> (2, "force"); "push.x" is push 0."""
    m = re.fullmatch(PUSH_KEY, key)
    return int(m.group(1) or 0), m.group(2)


def check_axis(axis: Axis, group, pushes: list, where: str):
    """That the axis names something of the group, with values it allows."""
    from .params import ParamError
    key = axis.key
    probe = axis.grid() if axis.values is not None else np.array(axis.range)
    if key.startswith("params."):
        name = key[len("params."):]
        if group.movement is None:
            raise SweepError(f"{where}: group '{group.name}' has no script, so no movement parameters")
        from .compound import as_compound
        known = as_compound(group.movement).param_dict
        if name not in known:
            raise SweepError(f"{where}: movement '{group.movement.name}' has no parameter '{name}'"
                             + did_you_mean(name, known, "parameters", prefix="params."))
        p = known[name]
        if p.type == "vector":
            raise SweepError(f"{where}: '{name}' is a vector parameter; sweep a scalar one")
        try:
            p.check(probe, "the swept values")
        except ParamError as e:
            raise SweepError(f"{where}: {e}") from None
        return
    m = re.fullmatch(r"variation\.(\w+)", key)
    if m:
        if m.group(1) not in VARIATION:
            raise SweepError(f"{where}: unknown variation '{m.group(1)}' (allowed: {', '.join(VARIATION)})")
        if probe.dtype.kind not in "if" or np.any(probe <= 0) or np.any(probe > 10):
            raise SweepError(f"{where}: {m.group(1)} values must be numbers in (0, 10]")
        return
    if re.fullmatch(PUSH_KEY, key):
        k, field = push_key(key)
        if field not in PUSH_FIELDS:
            raise SweepError(f"{where}: unknown push field '{field}' (allowed: "
                             + ", ".join(f"{f} ({u})" for f, u in PUSH_FIELDS.items()) + ")")
        if k >= len(pushes):
            raise SweepError(f"{where}: group '{group.name}' has {len(pushes)} [[push]] table"
                             f"{'s' if len(pushes) != 1 else ''}; add push {k} to the scene to sweep it")
        lo = {"force": 0.0, "yaw": -np.inf, "at": 0.0, "duration": 0.0}[field]
        if probe.dtype.kind not in "if" or np.any(probe < lo) or (field == "duration" and np.any(probe <= 0)):
            raise SweepError(f"{where}: push {field} values must be numbers "
                             + ("> 0" if field == "duration" else f">= {lo:g}" if np.isfinite(lo) else ""))
        return
    raise SweepError(f"{where}: '{key}' is not something a sweep can vary (allowed: {', '.join(AXIS_FORMS)})")


def check_sweep(spec: SweepSpec, groups: list, pushes: list):
    """The swept group (spec.group, default the first) after checking every axis against it."""
    names = [g.name for g in groups]
    if spec.group is not None and spec.group not in names:
        raise SweepError(f"sweep.group: '{spec.group}' names no character group (groups: {', '.join(names)})")
    g = groups[names.index(spec.group)] if spec.group is not None else groups[0]
    for a in spec.axes:
        check_axis(a, g, [p for p in pushes if p.group == g.name], f"sweep.params.{a.key}")
    return g


def parse_sweep(table: dict, where: str, overrides: dict | None = None, **settings) -> SweepSpec:
    """A SweepSpec from a scene's [sweep] table (may be {}), command-line axes
    ({key: text}) and settings (method, samples, seed, replicates, group, batch; None: the
    table's). Axes are checked against the scene by ``check_axis`` (Sweep does)."""
    allowed = {"group", "method", "samples", "seed", "replicates", "batch", "params"}
    for k in table:
        if k not in allowed:
            raise SweepError(f"{where}.{k}: unknown key{did_you_mean(k, sorted(allowed))}")
    get = lambda k, default: settings[k] if settings.get(k) is not None else table.get(k, default)  # noqa: E731
    method = get("method", "grid")
    if method not in METHODS:
        raise SweepError(f"{where}.method: must be one of {', '.join(METHODS)}, got {method!r}")
    ints = {}
    for k, default, lo in (("samples", 64, 1), ("seed", 0, 0), ("replicates", 1, 1), ("batch", 0, 0)):
        v = get(k, default)
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
            raise SweepError(f"{where}.{k}: must be an integer >= {lo}, got {v!r}")
        ints[k] = v
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise SweepError(f"{where}.params: must be a table of KEY = {{values | range}}")
    axes = {k: parse_axis(k, v, f"{where}.params.{k}", method) for k, v in params.items()}
    for k, text in (overrides or {}).items():
        axes[k] = parse_axis(k, text, f"--param {k}={text}", method)
    if not axes:
        raise SweepError(f"{where}: nothing to sweep: give [sweep.params] in the scene or --param KEY=SPEC "
                         f"(KEY one of {', '.join(AXIS_FORMS)})")
    group = get("group", None)
    if group is not None and not isinstance(group, str):
        raise SweepError(f"{where}.group: must be a group name, got {group!r}")
    spec = SweepSpec(tuple(axes.values()), method, ints["samples"], ints["seed"], ints["replicates"], group,
                     ints["batch"])
    if spec.method == "grid" and spec.variants > 10_000_000:
        raise SweepError(f"{where}: the grid has {spec.variants:,} variants; use fewer steps or random / lhs")
    return spec
