"""The muscle table of a character: the curves of its muscle pairs (kernels/muscles.py).

Peak torques come from the character's actuators (``Character.strength_pos/neg``, per
variant). Everything else has defaults from human joint-strength data, and a character may
refine them in a table beside its MJCF, ``<name>.muscles.toml``:

    [default]                 # every actuated DOF
    vmax = 12.0               # rad/s (m/s): shortening speed at which VFC reaches 0
    [dof."knee_flex_*"]       # DOFs whose names match the pattern (fnmatch), in file order
    vmax = 16.0

Keys (unit): ``vmax`` (rad/s), ``rise`` and ``fall`` (1/s: strain change per second),
``optimum`` (rad: where StrainF peaks; default mid-range), ``width`` (rad: where it has fallen
to half; default half the range), ``floor`` (StrainF's lowest fraction), ``relax_stiffness``
(N m at the joint limit; default 5 % of the larger peak of each variant, at least 5 N m), ``relax_margin`` (rad inside the
limit where RelaxF starts), ``relax_scale`` (rad: e-folding of its exponential rise).

Defaults: vmax 12 rad/s (maximal joint angular velocities of 10-20 rad/s in adults); rise
25/s and fall 12.5/s (activation in about 40 ms, relaxation in about 80 ms); force-length
peaking mid-range and halving at the ends of the range, never below 0.4 (torque-angle data
of Anderson et al. 2007); passive torque from 0.1 rad inside the limit, 5 % of peak (at least 5 N m, tissue) at the
limit, rising e-fold per 0.05 rad.
"""

from __future__ import annotations

import fnmatch
import pathlib
import tomllib

import numpy as np

DEFAULTS = dict(vmax=12.0, rise=25.0, fall=12.5, floor=0.4, relax_margin=0.1, relax_scale=0.05)
KEYS = {"vmax", "rise", "fall", "optimum", "width", "floor", "relax_stiffness", "relax_margin", "relax_scale"}
PASSIVE_FLOOR = 5.0  # N m at the limit: tissue, there even when the muscles are weak or absent
UNLIMITED_RANGE = np.pi  # rad: the range assumed for the curves of a DOF without limits


class MuscleTableError(ValueError):
    pass


def muscle_table(ch) -> dict[str, np.ndarray]:
    """Per-DOF parameters [nv] (the peaks and relax_stiffness [V, nv], per variant) of the
    character's muscle pairs."""
    nv = ch.nv
    lo, hi = ch.dof_range[:, 0].copy(), ch.dof_range[:, 1].copy()
    unlimited = ~np.isfinite(lo) | ~np.isfinite(hi)
    lo[unlimited], hi[unlimited] = -UNLIMITED_RANGE, UNLIMITED_RANGE
    peak = np.maximum(ch.strength_pos, ch.strength_neg)  # [V, nv]: each variant's own
    t = {k: np.full(nv, v) for k, v in DEFAULTS.items()}
    t.update(optimum=(lo + hi) / 2, width=np.maximum((hi - lo) / 2, 1e-3),
             relax_stiffness=np.maximum(0.05 * peak, PASSIVE_FLOOR), lower=lo, upper=hi)
    path = pathlib.Path(ch.source).with_name(pathlib.Path(ch.source).stem + ".muscles.toml")
    if path.is_file():
        _apply_file(t, path, ch.dof_names)
    for k in ("vmax", "rise", "fall", "width", "relax_scale"):
        if np.any(t[k] <= 0):
            raise MuscleTableError(f"{path}: {k} must be > 0 for every DOF")
    t["peak_pos"], t["peak_neg"] = ch.strength_pos, ch.strength_neg
    return t


def _apply_file(t, path, dof_names):
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise MuscleTableError(f"{path}: {e}") from None
    unknown = set(data) - {"default", "dof"}
    if unknown:
        raise MuscleTableError(f"{path}: unknown table [{sorted(unknown)[0]}] (allowed: [default], [dof.\"NAME\"])")
    sections = [("default", "*", data.get("default", {}))]
    sections += [(f'dof."{pat}"', pat, vals) for pat, vals in data.get("dof", {}).items()]
    for where, pattern, values in sections:
        idx = [k for k, name in enumerate(dof_names) if fnmatch.fnmatchcase(name, pattern)]
        if not idx:
            raise MuscleTableError(f"{path}: [{where}] matches no DOF")
        for key, value in values.items():
            if key not in KEYS:
                from .suggest import did_you_mean
                raise MuscleTableError(f"{path}: [{where}] unknown key '{key}'{did_you_mean(key, sorted(KEYS))}")
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise MuscleTableError(f"{path}: [{where}] {key} must be a number, got {value!r}")
            t[key][..., idx] = float(value)


def make_muscles(ch, device):
    """The muscle table on a Warp device (kernels.muscles.Muscles)."""
    import warp as wp

    from .kernels.muscles import Muscles
    t = muscle_table(ch)
    mu = Muscles()
    f = lambda a: wp.array(np.ascontiguousarray(a, np.float32), dtype=float, device=device)  # noqa: E731
    mu.peak_pos, mu.peak_neg = f(t["peak_pos"]), f(t["peak_neg"])
    for k in ("optimum", "width", "floor", "vmax", "rise", "fall", "relax_margin", "relax_scale", "lower", "upper"):
        setattr(mu, k, f(t[k]))
    mu.relax_k = f(t["relax_stiffness"] / (np.exp(t["relax_margin"] / t["relax_scale"]) - 1.0))
    return mu
