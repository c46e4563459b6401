"""``Param``: a typed, validated parameter of a movement (the paper's Param = name, type, domain, value).

Types and domains:
    float   [lo, hi] (either may be -inf / inf)        values: numbers
    int     [lo, hi]                                   values: integers
    bool    (no domain)                                values: true / false
    choice  [option, ...]                              values: one of the options (strings)
    vector  [[lo, hi], ...] one interval per component values: sequences of that length

Per-instance values: ``resolve`` turns what a user gives (nothing: the default; a scalar:
the same for every instance; an array with one row per instance) into an array with leading
axis N, after checking every element.
"""

from __future__ import annotations

import dataclasses

import numpy as np

TYPES = ("float", "int", "bool", "choice", "vector")


class ParamError(ValueError):
    pass


@dataclasses.dataclass(frozen=True)
class Param:
    name: str
    type: str = "float"
    domain: tuple | None = None
    default: object = None
    unit: str = ""
    doc: str = ""

    def __post_init__(self):
        if self.type not in TYPES:
            raise ParamError(f"parameter '{self.name}': unknown type '{self.type}' (allowed: {', '.join(TYPES)})")
        dom = self.domain
        if self.type in ("float", "int"):
            dom = (-np.inf, np.inf) if dom is None else tuple(dom)
            if len(dom) != 2 or not dom[0] <= dom[1]:
                raise ParamError(f"parameter '{self.name}': domain must be [lo, hi] with lo <= hi, got {self.domain}")
        elif self.type == "choice":
            if not dom or not all(isinstance(o, str) for o in dom):
                raise ParamError(f"parameter '{self.name}': a choice needs its options, a list of strings")
            dom = tuple(dom)
        elif self.type == "vector":
            if not dom or any(len(iv) != 2 or not iv[0] <= iv[1] for iv in dom):
                raise ParamError(f"parameter '{self.name}': a vector's domain is one [lo, hi] per component")
            dom = tuple(tuple(iv) for iv in dom)
        object.__setattr__(self, "domain", dom)
        if self.default is None:
            raise ParamError(f"parameter '{self.name}': every parameter needs a default")
        self.check(self.default, "the default")

    def describe_domain(self) -> str:
        if self.type in ("float", "int"):
            return f"[{self.domain[0]:g}, {self.domain[1]:g}]"
        if self.type == "choice":
            return "one of " + ", ".join(repr(o) for o in self.domain)
        if self.type == "vector":
            return " x ".join(f"[{a:g}, {b:g}]" for a, b in self.domain)
        return "true or false"

    def check(self, value, where: str = "value"):
        """The value as a numpy array of this type (any leading shape), or ParamError."""
        bad = lambda why: ParamError(  # noqa: E731
            f"parameter '{self.name}' ({self.type}, {self.describe_domain()}): {where} {_short(value)} {why}")
        a = np.asarray(value)
        if self.type == "bool":
            if a.dtype != bool:
                raise bad("is not a bool")
            return a
        if self.type == "choice":
            if a.dtype.kind not in "US" or not np.all(np.isin(a, self.domain)):
                raise bad("is not among the options")
            return a.astype(str)
        if a.dtype == bool or a.dtype.kind not in "iuf":
            raise bad("is not a number")
        if self.type == "int" and a.dtype.kind == "f":
            if not np.all(np.isfinite(a) & (a == np.round(a))):
                raise bad("is not an integer")
            a = a.astype(np.int64)
        if self.type == "float":
            a = a.astype(float)
            if np.any(np.isnan(a)):
                raise bad("is NaN")
        if self.type == "vector":
            if a.ndim < 1 or a.shape[-1] != len(self.domain):
                raise bad(f"does not have {len(self.domain)} components")
            lo, hi = np.array(self.domain, float).T
            a = a.astype(float)
        else:
            lo, hi = self.domain
        if np.any(a < lo) or np.any(a > hi):
            raise bad("is outside the domain")
        return a

    def resolve(self, value, n: int, where: str = "value") -> np.ndarray:
        """Per-instance values [n] ([n, dim] for a vector) from None (default), a scalar or [n] values."""
        a = self.check(self.default if value is None else value, where)
        scalar_ndim = 1 if self.type == "vector" else 0
        if a.ndim == scalar_ndim:
            return np.broadcast_to(a, (n,) + a.shape).copy()
        if a.ndim == scalar_ndim + 1 and len(a) == n:
            return a
        raise ParamError(f"parameter '{self.name}': {where} needs one value or {n} (one per instance), "
                         f"got shape {list(a.shape)}")


def _short(value) -> str:
    a = np.asarray(value)
    return repr(value) if a.size <= 4 else f"{a.ravel()[:3].tolist()}... (shape {list(a.shape)})"


def resolve_params(params: dict[str, Param], values: dict | None, n: int, owner: str) -> dict[str, np.ndarray]:
    """Every parameter's per-instance values from a user's dict; unknown names are errors."""
    values = dict(values or {})
    unknown = sorted(set(values) - set(params))
    if unknown:
        from .suggest import did_you_mean
        raise ParamError(f"{owner}: unknown parameter '{unknown[0]}'{did_you_mean(unknown[0], params, 'parameters')}")
    out = {}
    for name, p in params.items():
        try:
            out[name] = p.resolve(values.get(name), n)
        except ParamError as e:
            raise ParamError(f"{owner}: {e}") from None
    return out
