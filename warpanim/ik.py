"""Inverse kinematics for many instances at once: ``wa.ik.solve``.

    res = wa.ik.solve(ch, [wa.ik.Target("hand_r", position=[[0.4, -0.2, 1.3]] * N),
                           wa.ik.Target("foot_l", position=feet_l, orientation=quats_wxyz)], q0=q)
    res.q [N, nq], res.position_error [N, T] (m), res.orientation_error [N, T] (rad), res.iterations [N]

Damped least squares on the device (kernels/ik.py), joint ranges respected (a DOF is clamped to
its range after every step). A reachable target is met to ``tol`` (default 0.1 mm); an
unreachable one ends at the closest pose the damped iteration finds, with finite q, and its
error says how far off it is. By default every DOF but the free root's may move (``dofs``:
the names of those that may).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import warp as wp

from ._warp import resolve_device
from .character import Character
from .dynamics import _batch
from .kernels import dynamics as K
from .kernels.ik import ik_kernel


@dataclasses.dataclass
class Target:
    """A point of a body (``point``, m in the body frame; default its origin) to a world
    ``position`` ([3] or [N, 3], m) and, optionally, the body to a world ``orientation``
    ([4] or [N, 4], unit quaternion w x y z)."""

    body: str
    position: object
    orientation: object = None
    point: tuple = (0.0, 0.0, 0.0)


@dataclasses.dataclass
class IKResult:
    q: np.ndarray  # [N, nq]
    position_error: np.ndarray  # [N, T] m
    orientation_error: np.ndarray  # [N, T] rad (0 for targets without orientation)
    iterations: np.ndarray  # [N]


def solve(ch: Character, targets: list, q0=None, dofs=None, iterations: int = 200, damping: float = 0.02,
          max_step: float = 0.2, tol: float = 1e-4, null_gain: float = 0.05, restarts=(0.0, 0.3, 0.6),
          device=None) -> IKResult:
    """Poses whose target points reach their positions (and orientations); see the module
    docstring. q0 [N, nq] is the start (default the rest pose; N from the targets)."""
    if not isinstance(ch, Character):
        raise TypeError(f"expected a Character (warpanim.load_character), got {type(ch).__name__}")
    if not targets:
        raise ValueError("ik.solve needs at least one Target")
    dev = resolve_device(device)
    sizes = {np.asarray(t.position).shape[0] for t in targets if np.ndim(t.position) == 2}
    if q0 is not None:
        sizes.add(np.asarray(q0).shape[0] if np.ndim(q0) == 2 else 1)
    if len(sizes) > 1:
        raise ValueError(f"targets and q0 give different numbers of instances: {sorted(sizes)}")
    n = sizes.pop() if sizes else 1
    q = _batch("q0", ch.rest_pose()[np.arange(n) % ch.num_variants] if q0 is None else q0, ch.nq, n)
    body, point, pos, quat, orient = [], [], [], [], []
    for t in targets:
        if t.body not in ch.body_names:
            raise ValueError(f"ik target: '{t.body}' is not a body of '{ch.name}' (bodies: {', '.join(ch.body_names)})")
        body.append(ch.body_names.index(t.body) + 1)
        point.append(np.asarray(t.point, float).reshape(3))
        p = np.broadcast_to(np.asarray(t.position, float), (n, 3))
        if not np.isfinite(p).all():
            raise ValueError(f"ik target '{t.body}': position must be finite")
        pos.append(p)
        if t.orientation is None:
            quat.append(np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)))
            orient.append(0)
        else:
            w = np.broadcast_to(np.asarray(t.orientation, float), (n, 4))
            norm = np.linalg.norm(w, axis=1, keepdims=True)
            if not (np.isfinite(w).all() and np.all(norm > 0)):
                raise ValueError(f"ik target '{t.body}': orientation must be a non-zero quaternion w x y z")
            quat.append((w / norm)[:, [1, 2, 3, 0]])  # Warp's x y z w
            orient.append(1)
    movable = np.ones(ch.nv, np.int32)
    movable[ch.jnt_type[ch.dof_jnt] == 0] = 0  # the free root stays put by default
    if dofs is not None:
        movable[:] = 0
        movable[[ch.dof_index(x) for x in dofs]] = 1
    T, M = len(targets), 3 * len(targets) + 3 * sum(orient)
    lo, hi = ch.dof_range[:, 0], ch.dof_range[:, 1]
    f = lambda a, dt=float: wp.array(np.ascontiguousarray(a), dtype=dt, device=dev)  # noqa: E731
    z = lambda *shape: wp.zeros(shape, dtype=float, device=dev)  # noqa: E731
    m = ch.device_model(dev)
    lo32 = np.where(np.isfinite(lo), lo, -1e6).astype(np.float32)
    hi32 = np.where(np.isfinite(hi), hi, 1e6).astype(np.float32)
    fixed = [f(movable, int), f(lo32), f(hi32), f(np.array(body, np.int32), int), f(np.array(point, np.float32), wp.vec3),
             f(np.stack(pos, 1).astype(np.float32), wp.vec3), f(np.stack(quat, 1).astype(np.float32), wp.quat),
             f(np.array(orient, np.int32), int), int(iterations), float(damping), float(max_step), float(tol),
             float(null_gain)]
    scratch = [z(n, M, ch.nv), z(n, M, M), z(n, M), z(n, M), z(n, ch.nv), z(n, ch.nv)]
    data = K.make_data(m, n, dev)
    # a start at a limit can lead into a mirrored minimum (a knee bent backward against its
    # limit): instances that miss a target start again from poses blended toward mid-range
    mid = np.zeros(ch.nq, np.float32)
    hinge = ch.jnt_type != 0
    adr = ch.jnt_qposadr[hinge]
    mid[adr] = 0.5 * (lo32[ch.jnt_dofadr[hinge]] + hi32[ch.jnt_dofadr[hinge]])
    best = None
    for blend in restarts:
        start = q.copy()
        start[:, adr] = (1 - blend) * q[:, adr] + blend * mid[adr]
        qa = f(start)
        err_pos, err_rot, used = z(n, T), z(n, T), wp.zeros(n, dtype=int, device=dev)
        wp.launch(ik_kernel, dim=n, device=dev, inputs=[m, data, qa, *fixed, *scratch, err_pos, err_rot, used])
        res = IKResult(qa.numpy(), err_pos.numpy(), err_rot.numpy(), used.numpy())
        if best is None:
            best = res
        else:
            score = lambda r: r.position_error.max(1) + 0.1 * r.orientation_error.max(1)  # noqa: E731
            take = score(res) < score(best)
            for k in ("q", "position_error", "orientation_error", "iterations"):
                getattr(best, k)[take] = getattr(res, k)[take]
        if np.all(best.position_error <= tol) and np.all(best.orientation_error <= 10 * tol):
            break
    return best
