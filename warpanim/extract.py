"""Key states from recorded motion: ``extract(times, q, ch, tolerance)`` and
``warpanim extract CLIP.bvh --character humanoid --tolerance 2deg --out motions/NAME/``.

Following the paper's principles for elementary movements:

1. **Segments** where the character of the motion changes: a foot's contact with the ground
   appears or disappears (support points within ``contact_height`` of the ground), or a
   control link (pelvis, hands, feet) reverses a velocity component while moving faster than
   ``speed``. Cuts closer than ``min_segment`` s are merged.
2. **Fewest keys** per DOF and segment: the spline warpanim would build (from the segment's
   start value and velocity through the keys, at rest on the last, warpanim/splines.py) must
   stay within ``tolerance`` of the recorded curve at every frame. Keys are added greedily at
   the frame of largest error, so a larger tolerance never needs more keys. A DOF that stays
   within the tolerance of its start value gets no keys (it holds its pose). A segment whose
   DOFs need more than ``max_keys`` keys is halved until they do not.
3. **Movement files** (warpanim/movement_file.py), one per segment, with parameters
   ``amplitude`` (scales every DOF's excursion from its value at the start) and
   ``time_scale`` (stretches the timing), conditions from the clip (the feet that touch at the
   start; at the end, the feet that touch and the nominal duration elapsed), and a compound
   movement ``NAME`` that runs the segments in sequence.

The free root is not keyed: it moves as the physics moves it.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from .atomic import atomic_path
from .character import Character
from .splines import values_at

CONTROL_LINKS = ("pelvis", "hand_l", "hand_r", "foot_l", "foot_r")
FEET = {"left_foot": "foot_l", "right_foot": "foot_r"}


@dataclasses.dataclass
class Segment:
    start: int  # first frame
    stop: int  # last frame (inclusive)
    keys: dict  # dof name -> (times [K] s from the segment's start, values [K])
    initial_support: tuple  # support groups touching at the start
    final_support: tuple  # and at the end
    error: float  # largest spline error over the segment's DOFs (rad or m)


def fewest_keys(t: np.ndarray, p: np.ndarray, v0: float, tolerance: float, max_keys: int = 16):
    """Keys (times, values) for one DOF over one segment: t [F] from 0, p [F] recorded, v0 the
    start velocity. Greedy: the last frame, then the frame of largest error, until every frame
    is within the tolerance (or max_keys). Returns times, values and the largest error."""
    if np.max(np.abs(p - p[0])) <= tolerance:
        return np.zeros(0), np.zeros(0), float(np.max(np.abs(p - p[0])))
    chosen = [len(t) - 1]
    while True:
        idx = np.array(sorted(chosen))
        err = np.abs(values_at(t, p[0], v0, t[idx], p[idx]) - p)
        worst = int(np.argmax(err))
        if err[worst] <= tolerance or len(chosen) >= max_keys or worst in chosen:
            return t[idx], p[idx], float(err[worst])
        chosen.append(worst)


def _kinematics(ch: Character, q: np.ndarray) -> np.ndarray:
    from .dynamics import forward_kinematics
    return forward_kinematics(ch, q).astype(float)  # [F, nbody, 7]


def _support(ch: Character, x: np.ndarray, contact_height: float) -> dict[str, np.ndarray]:
    """Per foot group, [F] whether any of its support points is within contact_height of z = 0
    (x: the body poses [F, nbody, 7])."""
    from .rotations import qrot
    out = {}
    for group, body in FEET.items():
        if body not in ch.body_names:
            continue
        b = ch.body_names.index(body)
        pts = ch.support_pos[0][ch.support_body == b + 1]
        rad = ch.support_radius[0][ch.support_body == b + 1]
        z = (x[:, b, None, :3] + qrot(x[:, b, None, 3:], pts[None]))[..., 2] - rad[None]
        out[group] = z.min(1) < contact_height
    return out


def segment_cuts(ch: Character, times: np.ndarray, q: np.ndarray, contact_height=0.02, speed=0.2,
                 min_segment=0.3) -> list[int]:
    """Frames where a segment starts (the first is 0)."""
    x = _kinematics(ch, q)
    return _cuts(ch, times, x, _support(ch, x, contact_height), speed, min_segment)


def _cuts(ch, times, x, support, speed, min_segment) -> list[int]:
    cuts = set()
    for c in support.values():
        cuts |= set((np.nonzero(c[1:] != c[:-1])[0] + 1).tolist())
    dt = np.diff(times)[:, None]
    for body in CONTROL_LINKS:
        if body not in ch.body_names:
            continue
        v = np.diff(x[:, ch.body_names.index(body), :3], axis=0) / dt  # [F-1, 3]
        fast = np.abs(v) > speed
        flip = (np.sign(v[1:]) != np.sign(v[:-1])) & fast[1:] & fast[:-1]
        cuts |= set((np.nonzero(flip.any(1))[0] + 1).tolist())
    out = [0]
    for c in sorted(cuts):
        if times[c] - times[out[-1]] >= min_segment and times[-1] - times[c] >= min_segment:
            out.append(c)
    return out


def extract(times, q, ch: Character, tolerance: float, contact_height: float = 0.02, speed: float = 0.2,
            min_segment: float = 0.3, max_keys: int = 16) -> list[Segment]:
    """Segments with their keys (module docstring); times [F] s, q [F, nq]."""
    times, q = np.asarray(times, float), np.asarray(q, float)
    if q.ndim != 2 or q.shape[1] != ch.nq or len(times) != len(q) or len(q) < 3:
        raise ValueError(f"need times [F] and q [F, {ch.nq}] with F >= 3, got {times.shape} and {q.shape}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0, got {tolerance}")
    x = _kinematics(ch, q)
    support = _support(ch, x, contact_height)
    cuts = _cuts(ch, times, x, support, speed, min_segment) + [len(q) - 1]
    qd = np.gradient(q, times, axis=0)
    touch = lambda f: tuple(g for g, c in support.items() if c[f])  # noqa: E731

    def segment(a, b):
        """The segment a..b, or its halves where max_keys do not hold the tolerance."""
        t = times[a:b + 1] - times[a]
        keys, worst = {}, 0.0
        for k, name in enumerate(ch.dof_names):
            if ch.jnt_type[ch.dof_jnt[k]] == 0:
                continue  # the free root: unactuated
            col = ch.qpos_column(k)
            kt, kv, err = fewest_keys(t, q[a:b + 1, col], qd[a, col], tolerance, max_keys)
            worst = max(worst, err)
            if len(kt):
                keys[name] = (kt, kv)
        if worst > tolerance and b - a >= 2:
            m = (a + b) // 2
            return segment(a, m) + segment(m, b)
        return [Segment(a, b, keys, touch(a), touch(b), worst)]

    return [s for a, b in zip(cuts[:-1], cuts[1:]) for s in segment(a, b)]


def _support_condition(groups: tuple) -> str:
    """The condition "these foot groups touch" in the movement file format ("" for none)."""
    parts = [f'{{ support = "{g}" }}' for g in groups]
    return parts[0] if len(parts) == 1 else ("{ all = [" + ", ".join(parts) + "] }" if parts else "")


def write_movements(segments: list, times, q, ch: Character, name: str, out_dir, source: str = "",
                    tolerance: float = 0.0) -> list[pathlib.Path]:
    """One movement file per segment (``NAME_01.toml`` ...) and the compound ``NAME.toml``, each
    written atomically into out_dir."""
    out_dir = pathlib.Path(out_dir)
    times = np.asarray(times, float)
    written, parts = [], []
    for s, seg in enumerate(segments, 1):
        part = f"{name}_{s:02d}"
        D = times[seg.stop] - times[seg.start]
        lines = [f"# Extracted by warpanim extract from {source or 'a clip'}: frames {seg.start}..{seg.stop} "
                 f"(t = {times[seg.start]:.3f} to {times[seg.stop]:.3f} s), tolerance {tolerance:.4g}.",
                 f'name = "{part}"', f'doc = "Part {s} of {len(segments)} of {name} ({D:.2f} s, '
                 f'{sum(len(v[0]) for v in seg.keys.values())} keys)."', f'duration = "time_scale * {D:.6g}"', "",
                 "[params.amplitude]", 'type = "float"', "domain = [0.0, 2.0]", "default = 1.0",
                 'doc = "scales every DOF\'s excursion from its value at the start"', "",
                 "[params.time_scale]", 'type = "float"', "domain = [0.25, 4.0]", "default = 1.0", 'unit = ""',
                 'doc = "stretches the timing (2: half as fast)"', ""]
        for dof, (kt, kv) in seg.keys.items():
            col = ch.qpos_column(dof)
            v0 = q[seg.start, col]
            lines += ["[[keys]]", f'dof = "{dof}"',
                      "times = [" + ", ".join(f'"time_scale * {x:.6g}"' for x in kt) + "]",
                      "values = [" + ", ".join(f'"current + amplitude * ({x - v0:.6g})"' for x in kv) + "]", ""]
        lines.append("[conditions]")
        init = _support_condition(seg.initial_support)
        if init:
            lines.append(f"initial = {init}")
        end = _support_condition(seg.final_support)
        elapsed = "{ elapsed = [1.0, inf], relative = true }"
        lines.append(f"final = {{ all = [{end}, {elapsed}] }}" if end else f"final = {elapsed}")
        path = out_dir / f"{part}.toml"
        with atomic_path(path) as tmp:
            tmp.write_text("\n".join(lines) + "\n")
        written.append(path)
        parts.append(part)
    comp = out_dir / f"{name}.toml"
    text = (f"# The parts of {source or 'a clip'} in sequence (warpanim extract).\n"
            f'name = "{name}"\ndoc = "{len(parts)} extracted parts in sequence."\n\n[[track]]\n'
            "parts = [" + ", ".join(f'"{p}"' for p in parts) + "]\n")
    with atomic_path(comp) as tmp:
        tmp.write_text(text)
    return written + [comp]


def parse_tolerance(text: str) -> float:
    """"2deg", "0.03rad", "0.03" (rad, or m for a slide DOF)."""
    t = str(text).strip().lower()
    try:
        if t.endswith("deg"):
            return float(np.radians(float(t[:-3])))
        return float(t[:-3]) if t.endswith("rad") else float(t)
    except ValueError:
        raise ValueError(f"tolerance '{text}': give a number with deg or rad, e.g. 2deg or 0.03rad") from None
