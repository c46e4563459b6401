"""BVH export of one instance: ``wa.export_bvh(result, "out/walker.bvh", instance=0)``.

One BVH joint per body, parents first, named as the MJCF bodies; offsets are the rest pose's
parent-relative translations (m, the instance's body scale); a leaf's End Site is its far end
(``end_site``), so that an importer sees which way it points. The root has position and
rotation channels; a joint whose translation changes during the clip (a slide joint, or a
hinge off its body's origin) gets position channels too. Rotations are Z X Y Euler angles
in degrees (Zrotation Xrotation Yrotation, the common order). BVH is Y-up: the stage's
(x, y, z) is written as (x, z, -y). The frame time is 1 / fps. Written atomically.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .atomic import atomic_path
from .dynamics import forward_kinematics
from .rotations import matrix
from .usd import local_transforms

Z_UP_TO_Y_UP = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])


def euler_zxy(R):
    """Angles (z, x, y) in rad with R = Rz(z) Rx(x) Ry(y), for R [..., 3, 3]."""
    x = np.arcsin(np.clip(R[..., 2, 1], -1.0, 1.0))
    z = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    y = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    return np.stack([z, x, y], -1)


def end_site(ch, b: int) -> np.ndarray:
    """The far end of a leaf body b (1-based) in its frame, m: its support point farthest from
    its origin (a foot's toe, a hand's fingertips, the top of the head), else the origin."""
    pts = ch.support_pos[0][ch.support_body == b]
    return pts[np.argmax(np.linalg.norm(pts, axis=1))] if len(pts) else np.zeros(3)


def export_bvh(result, path, instance: int = 0):
    ch, i = result.character, int(instance)
    if not 0 <= i < result.num_instances:
        raise IndexError(f"instance {i} out of range 0..{result.num_instances - 1}")
    if len(result.times) == 0:
        raise ValueError("the result has no frames")
    C = Z_UP_TO_Y_UP
    x = forward_kinematics(ch.variant(i), result.q[:, i]).astype(float)  # [F, nbody, 7]
    t, r = local_transforms(ch, x)
    t = t @ C.T
    R = C @ matrix(r) @ C.T
    ang = np.degrees(euler_zxy(R))  # [F, nbody, 3]
    moving = np.ptp(t, axis=0).max(-1) > 1e-6
    roots = ch.body_parent[1:] == 0
    lines = ["HIERARCHY"]
    children = {b: [c for c in range(1, ch.nbody + 1) if ch.body_parent[c] == b] for b in range(ch.nbody + 1)}
    order = []

    def emit(b, depth):
        k = b - 1
        pad = "  " * depth
        kind = "ROOT" if depth == 0 else "JOINT"
        lines.append(f"{pad}{kind} {ch.body_names[k]}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET " + " ".join(f"{v:.6f}" for v in t[0, k]))
        pos = roots[k] or moving[k]
        chans = (["Xposition", "Yposition", "Zposition"] if pos else []) + ["Zrotation", "Xrotation", "Yrotation"]
        lines.append(f"{pad}  CHANNELS {len(chans)} " + " ".join(chans))
        order.append((k, pos))
        for c in children[b]:
            emit(c, depth + 1)
        if not children[b]:
            end = C @ end_site(ch.variant(i), b)
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET " + " ".join(f"{v:.6f}" for v in end),
                          pad + "  }"])
        lines.append(pad + "}")

    roots_list = children[0]
    if len(roots_list) != 1:
        raise ValueError(f"BVH holds one tree; character '{ch.name}' has {len(roots_list)} root bodies")
    emit(roots_list[0], 0)
    F = len(result.times)
    lines += ["MOTION", f"Frames: {F}", f"Frame Time: {1.0 / result.fps:.6f}"]
    cols = []
    for k, pos in order:
        if pos:
            cols.append(t[:, k])
        cols.append(ang[:, k])
    data = np.concatenate(cols, 1)
    lines += [" ".join(f"{v:.6f}" for v in row) for row in data]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


class BVHError(ValueError):
    pass


AXES = {"X": 0, "Y": 1, "Z": 2}


@dataclasses.dataclass
class Clip:
    """A BVH clip: joints parents first (``parent`` -1 for a root), offsets in the file's units,
    each joint's channels as in the file, and frames [F, channels] (degrees for rotations)."""

    names: list
    parent: np.ndarray  # [J]
    offset: np.ndarray  # [J, 3]
    channels: list  # per joint: e.g. ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    frames: np.ndarray  # [F, C]
    frame_time: float  # s
    end_sites: dict  # joint index -> End Site offset [3]

    def local(self) -> tuple[np.ndarray, np.ndarray]:
        """Per frame and joint: translation [F, J, 3] (offset, plus position channels) and
        rotation matrix [F, J, 3, 3], the product of the rotation channels in file order
        (R = R_c1 R_c2 R_c3, rotating child coordinates into the parent's)."""
        F, J = len(self.frames), len(self.names)
        t = np.broadcast_to(self.offset, (F, J, 3)).copy()
        R = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
        col = 0
        for j, chans in enumerate(self.channels):
            pos = np.zeros((F, 3))
            has_pos = False
            for c in chans:
                v = self.frames[:, col]
                col += 1
                axis = AXES[c[0]]
                if c.endswith("position"):
                    pos[:, axis] = v
                    has_pos = True
                else:
                    R[:, j] = R[:, j] @ _axis_rotation(axis, np.radians(v))
            if has_pos:
                t[:, j] = pos  # position channels replace the offset (the usual reading)
        return t, R

    def world(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions [F, J, 3] and rotations [F, J, 3, 3] of every joint."""
        t, R = self.local()
        P, W = np.zeros_like(t), np.zeros_like(R)
        for j, p in enumerate(self.parent):
            if p < 0:
                P[:, j], W[:, j] = t[:, j], R[:, j]
            else:
                P[:, j] = P[:, p] + np.einsum("fab,fb->fa", W[:, p], t[:, j])
                W[:, j] = W[:, p] @ R[:, j]
        return P, W


def _axis_rotation(axis: int, a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[..., axis, axis] = 1
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def read_bvh(path) -> Clip:
    """Read a BVH file (any Euler order, position channels on any joint). BVHError names the
    file and line of what is wrong."""
    import pathlib
    path = pathlib.Path(path)
    lines = path.read_text().splitlines()
    toks = [(n + 1, w) for n, line in enumerate(lines) for w in line.split()]
    k = 0

    def take(expect=None):
        nonlocal k
        if k >= len(toks):
            raise BVHError(f"{path}: the file ends early" + (f" (expected '{expect}')" if expect else ""))
        ln, w = toks[k]
        k += 1
        if expect is not None and w.upper() != expect.upper():
            raise BVHError(f"{path}:{ln}: expected '{expect}', got '{w}'")
        return ln, w

    def number(what):
        ln, w = take()
        try:
            return float(w)
        except ValueError:
            raise BVHError(f"{path}:{ln}: {what} must be a number, got '{w}'") from None

    names, parent, offset, channels, end_sites = [], [], [], [], {}
    take("HIERARCHY")

    def joint(p, kind_line):
        j = len(names)
        ln, name = take()
        names.append(name)
        parent.append(p)
        take("{")
        take("OFFSET")
        offset.append([number("OFFSET") for _ in range(3)])
        ln, w = take("CHANNELS")
        ln, w = take()
        if not w.isdigit():
            raise BVHError(f"{path}:{ln}: CHANNELS needs a count, got '{w}'")
        chans = []
        for _ in range(int(w)):
            ln, c = take()
            if c[:1] not in AXES or c[1:] not in ("position", "rotation"):
                raise BVHError(f"{path}:{ln}: unknown channel '{c}' (allowed: X|Y|Z position|rotation)")
            chans.append(c)
        channels.append(chans)
        while True:
            ln, w = take()
            if w.upper() == "JOINT":
                joint(j, ln)
            elif w.upper() == "END":
                take("Site")
                take("{")
                take("OFFSET")
                end_sites[j] = np.array([number("OFFSET") for _ in range(3)])
                take("}")
            elif w == "}":
                return
            else:
                raise BVHError(f"{path}:{ln}: expected JOINT, End Site or '}}' in joint '{name}', got '{w}'")

    while k < len(toks) and toks[k][1].upper() == "ROOT":
        ln, _ = take()
        joint(-1, ln)
    if not names:
        raise BVHError(f"{path}: no ROOT joint")
    take("MOTION")
    take("Frames:")
    ln, w = take()
    if not w.isdigit():
        raise BVHError(f"{path}:{ln}: Frames: needs a count, got '{w}'")
    nframes = int(w)
    take("Frame")
    take("Time:")
    dt = number("Frame Time")
    if not dt > 0:
        raise BVHError(f"{path}: Frame Time must be > 0, got {dt}")
    C = sum(len(c) for c in channels)
    rest = toks[k:]
    if len(rest) != nframes * C:
        raise BVHError(f"{path}: {nframes} frames of {C} channels need {nframes * C} numbers, got {len(rest)}"
                       + (f" (from line {rest[0][0]})" if rest else ""))
    try:
        frames = np.array([float(w) for _, w in rest], float).reshape(nframes, C)
    except ValueError:
        bad = next((ln, w) for ln, w in rest if not _is_number(w))
        raise BVHError(f"{path}:{bad[0]}: a frame value must be a number, got '{bad[1]}'") from None
    return Clip(names, np.array(parent), np.array(offset, float), channels, frames, dt, end_sites)


def _is_number(w: str) -> bool:
    try:
        float(w)
        return True
    except ValueError:
        return False
