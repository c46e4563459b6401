"""Batched inverse kinematics, one thread per instance: damped least squares with joint limits.

Per iteration, for instance i: kinematics of q; the residual e [M] of the targets (3 rows for
a point's world position, 3 for a body's world orientation as a rotation vector); the Jacobian
J [M, nv] from the motion subspaces cdof (a point p on body b moves with v_k + w_k x (p - c)
for every DOF k of b and its ancestors, c the tree origin); the step
dq = J^T (J J^T + lambda^2 I)^-1 e over the DOFs that may move, solved again without the DOFs
that sit at a limit and that the step pushes past it (an active set: otherwise a clamped DOF
drags the others the wrong way), plus, in the first half of the iterations, a pull of
``null_gain`` toward mid-range projected off the targets; scaled to at most ``max_step``; q
advanced (a free joint's orientation by the exponential map) and clamped to the joint ranges.
An instance stops when every position error is below ``tol`` (m) and every orientation error
below 10 tol (rad), or after ``iterations``.
"""

import warp as wp

from .dynamics import FREE, Data, Model, kinematics

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def _rotvec(r: wp.quat):
    """Rotation vector (axis times angle, rad) of a unit quaternion (Warp xyzw), angle in [0, pi]."""
    if r[3] < 0.0:
        r = wp.quat(-r[0], -r[1], -r[2], -r[3])
    s = wp.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    out = wp.vec3(0.0)
    if s > 1.0e-9:
        out = wp.vec3(r[0], r[1], r[2]) * (2.0 * wp.atan2(s, r[3]) / s)
    return out


@wp.func
def cholesky_solve(L: wp.array3d(dtype=float), i: int, M: int, b: wp.array2d(dtype=float), x: wp.array2d(dtype=float)):
    """x[i] = (L L^T)^-1 b[i] for the lower Cholesky factor L[i] (M x M); x may be b."""
    for r in range(M):
        s = b[i, r]
        for k in range(r):
            s = s - L[i, r, k] * x[i, k]
        x[i, r] = s / L[i, r, r]
    for rr in range(M):
        r = M - 1 - rr
        s = x[i, r]
        for k in range(r + 1, M):
            s = s - L[i, k, r] * x[i, k]
        x[i, r] = s / L[i, r, r]


@wp.func
def _residual(m: Model, d: Data, i: int, tgt_body: wp.array(dtype=int), tgt_point: wp.array(dtype=wp.vec3),
              tgt_pos: wp.array2d(dtype=wp.vec3), tgt_quat: wp.array2d(dtype=wp.quat), tgt_orient: wp.array(dtype=int),
              e: wp.array2d(dtype=float), err_pos: wp.array2d(dtype=float), err_rot: wp.array2d(dtype=float)):
    """The residual e [N, M] of instance i and its per-target errors err_pos, err_rot [N, T]."""
    r = int(0)
    for t in range(tgt_body.shape[0]):
        b = tgt_body[t]
        p = d.xpos[b, i] + wp.quat_rotate(d.xquat[b, i], tgt_point[t])
        dp = tgt_pos[i, t] - p
        for k in range(3):
            e[i, r + k] = dp[k]
        err_pos[i, t] = wp.length(dp)
        r = r + 3
        if tgt_orient[t] != 0:
            w = _rotvec(tgt_quat[i, t] * wp.quat_inverse(d.xquat[b, i]))
            for k in range(3):
                e[i, r + k] = w[k]
            err_rot[i, t] = wp.length(w)
            r = r + 3


@wp.func
def jacobian(m: Model, d: Data, i: int, movable: wp.array(dtype=int), tgt_body: wp.array(dtype=int),
             tgt_point: wp.array(dtype=wp.vec3), tgt_orient: wp.array(dtype=int), J: wp.array3d(dtype=float)):
    """J[i] [M, nv]: the targets' rows over the movable DOFs of each body and its ancestors."""
    for r in range(J.shape[1]):
        for k in range(m.nv):
            J[i, r, k] = 0.0
    r = int(0)
    for t in range(tgt_body.shape[0]):
        b = tgt_body[t]
        p = d.xpos[b, i] + wp.quat_rotate(d.xquat[b, i], tgt_point[t])
        c = d.xorigin[m.body_root[b], i]
        bb = b
        while bb > 0:
            for k in range(m.body_dofadr[bb], m.body_dofadr[bb] + m.body_dofnum[bb]):
                if movable[k] != 0:
                    w = wp.spatial_top(d.cdof[k, i])
                    v = wp.spatial_bottom(d.cdof[k, i]) + wp.cross(w, p - c)
                    for a in range(3):
                        J[i, r + a, k] = v[a]
                    if tgt_orient[t] != 0:
                        for a in range(3):
                            J[i, r + 3 + a, k] = w[a]
            bb = m.body_parent[bb]
        r = r + 3
        if tgt_orient[t] != 0:
            r = r + 3


@wp.func
def damped_cholesky(J: wp.array3d(dtype=float), i: int, nv: int, damping: float, A: wp.array3d(dtype=float)):
    """A[i] = the lower Cholesky factor of J J^T + damping^2 I (M x M)."""
    M = J.shape[1]
    for a in range(M):
        for b in range(a + 1):
            s = float(0.0)
            for k in range(nv):
                s = s + J[i, a, k] * J[i, b, k]
            if a == b:
                s = s + damping * damping
            A[i, a, b] = s
    for a in range(M):
        for b in range(a + 1):
            s = A[i, a, b]
            for k in range(b):
                s = s - A[i, a, k] * A[i, b, k]
            if a == b:
                A[i, a, a] = wp.sqrt(wp.max(s, 1.0e-12))
            else:
                A[i, a, b] = s / A[i, b, b]


@wp.func
def advance(m: Model, i: int, q: wp.array2d(dtype=float), dq: wp.array2d(dtype=float), scale: float,
            movable: wp.array(dtype=int), lower: wp.array(dtype=float), upper: wp.array(dtype=float)):
    """q[i] += scale dq[i]: a free joint's orientation by the exponential map of its body-frame
    step (only if it may move), every other joint clamped to its range."""
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        da = m.jnt_dofadr[j]
        if m.jnt_type[j] == FREE:
            if movable[da] == 0:
                continue
            for k in range(3):
                q[i, a + k] = q[i, a + k] + scale * dq[i, da + k]
            w = wp.vec3(dq[i, da + 3], dq[i, da + 4], dq[i, da + 5]) * scale
            rot = wp.quat(q[i, a + 4], q[i, a + 5], q[i, a + 6], q[i, a + 3])
            ang = wp.length(w)
            if ang > 0.0:
                rot = wp.normalize(rot * wp.quat_from_axis_angle(w / ang, ang))
            q[i, a + 3] = rot[3]
            q[i, a + 4] = rot[0]
            q[i, a + 5] = rot[1]
            q[i, a + 6] = rot[2]
        else:
            q[i, a] = wp.clamp(q[i, a] + scale * dq[i, da], lower[da], upper[da])


@wp.kernel
def ik_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), movable: wp.array(dtype=int),
              lower: wp.array(dtype=float), upper: wp.array(dtype=float),
              tgt_body: wp.array(dtype=int), tgt_point: wp.array(dtype=wp.vec3), tgt_pos: wp.array2d(dtype=wp.vec3),
              tgt_quat: wp.array2d(dtype=wp.quat), tgt_orient: wp.array(dtype=int),
              iterations: int, damping: float, max_step: float, tol: float, null_gain: float,
              J: wp.array3d(dtype=float), A: wp.array3d(dtype=float), e: wp.array2d(dtype=float),
              y: wp.array2d(dtype=float), dq: wp.array2d(dtype=float), y2: wp.array2d(dtype=float),
              err_pos: wp.array2d(dtype=float), err_rot: wp.array2d(dtype=float), used: wp.array(dtype=int)):
    """q [N, nq] in and out; J [N, M, nv], A [N, M, M], e and y [N, M], dq and y2 [N, nv] scratch;
    err_pos [N, T] (m), err_rot [N, T] (rad), used [N] iterations."""
    i = wp.tid()
    M = e.shape[1]
    T = tgt_body.shape[0]
    it = int(0)
    while it <= iterations:
        kinematics(m, d, i, q)
        _residual(m, d, i, tgt_body, tgt_point, tgt_pos, tgt_quat, tgt_orient, e, err_pos, err_rot)
        done = int(1)
        for t in range(T):
            if err_pos[i, t] > tol or err_rot[i, t] > 10.0 * tol:
                done = 0
        if done == 1 or it == iterations:
            break
        jacobian(m, d, i, movable, tgt_body, tgt_point, tgt_orient, J)
        # two passes: the second without the DOFs at a limit that the first pushed past it
        for pass_ in range(2):
            damped_cholesky(J, i, m.nv, damping, A)
            cholesky_solve(A, i, M, e, y)
            for k in range(m.nv):  # dq = J^T y
                s = float(0.0)
                for r in range(M):
                    s = s + J[i, r, k] * y[i, r]
                dq[i, k] = s
            if pass_ == 1:
                break
            locked = int(0)
            for j in range(m.njnt):
                if m.jnt_type[j] != FREE:
                    k = m.jnt_dofadr[j]
                    x = q[i, m.jnt_qposadr[j]]
                    if (x <= lower[k] + 1.0e-6 and dq[i, k] < 0.0) or (x >= upper[k] - 1.0e-6 and dq[i, k] > 0.0):
                        for r in range(M):
                            J[i, r, k] = 0.0
                        locked = 1
            if locked == 0:
                break
        # in the first half of the iterations, a small pull of the free DOFs toward mid-range,
        # projected off the targets' rows: it chooses among redundant poses and lifts a chain
        # off a straight, singular limit. y2 = the pull z; e = J z; then A^-1 J z; dq += z - J^T A^-1 J z
        for j in range(m.njnt):
            if m.jnt_type[j] != FREE:
                k = m.jnt_dofadr[j]
                z = float(0.0)
                if movable[k] != 0 and 2 * it < iterations:  # the second half converges the targets alone
                    z = null_gain * (0.5 * (lower[k] + upper[k]) - q[i, m.jnt_qposadr[j]])
                y2[i, k] = z
        for r in range(M):
            s = float(0.0)
            for k in range(m.nv):
                s = s + J[i, r, k] * y2[i, k]
            e[i, r] = s
        cholesky_solve(A, i, M, e, e)
        big = float(0.0)
        for k in range(m.nv):
            s = y2[i, k]
            for r in range(M):
                s = s - J[i, r, k] * e[i, r]
            dq[i, k] = dq[i, k] + s
            big = wp.max(big, wp.abs(dq[i, k]))
        scale = float(1.0)
        if big > max_step:
            scale = max_step / big
        advance(m, i, q, dq, scale, movable, lower, upper)
        it = it + 1
    used[i] = it
