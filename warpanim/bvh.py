"""BVH export of one instance: ``wa.export_bvh(result, "out/walker.bvh", instance=0)``.

One BVH joint per body, parents first, named as the MJCF bodies; offsets are the rest pose's
parent-relative translations (m, the instance's body scale). The root has position and
rotation channels; a joint whose translation changes during the clip (a slide joint, or a
hinge off its body's origin) gets position channels too. Rotations are Z X Y Euler angles
in degrees (Zrotation Xrotation Yrotation, the common order). BVH is Y-up: the stage's
(x, y, z) is written as (x, z, -y). The frame time is 1 / fps. Written atomically.
"""

from __future__ import annotations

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
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0.000000 0.000000 0.000000", pad + "  }"])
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
