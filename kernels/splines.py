"""Ideal trajectories: piecewise cubic splines per instance and DOF, and the re-interpolation.

A DOF's ideal trajectory is ``n`` cubic segments; segment s starts at absolute time
``seg_t[i, k, s]`` (s) with coefficients (a, b, c, d) in the local time u = t - seg_t:
p = a + b u + c u^2 + d u^3. Before the first segment and with no segments the DOF holds
``hold`` at rest; past ``end_t`` it is the last key (= ``hold``) at rest (DESIGN.md step 6).

``fit_keys_kernel`` fits the segments from the keys uploaded (warpanim/splines.py is its
float64 reference). ``reinterp_acc`` is DESIGN.md step 6: the quintic that starts from the
actual p, p', p'' and ends on the ideal P, P', P'' at the preview time H; its second
derivative at dt is the acceleration commanded for the next step.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def spline_eval(seg_t: wp.array3d(dtype=float), seg_c: wp.array3d(dtype=wp.vec4), seg_n: wp.array2d(dtype=int),
                hold: wp.array2d(dtype=float), end_t: wp.array2d(dtype=float), i: int, k: int, t: float):
    """Ideal (p, p', p'') of DOF k of instance i at absolute time t (s)."""
    n = seg_n[i, k]
    if n <= 0 or t >= end_t[i, k] or t < seg_t[i, k, 0]:
        return wp.vec3(hold[i, k], 0.0, 0.0)
    s = int(0)
    for j in range(1, n):
        if t >= seg_t[i, k, j]:
            s = j
    c = seg_c[i, k, s]
    u = t - seg_t[i, k, s]
    return wp.vec3(c[0] + u * (c[1] + u * (c[2] + u * c[3])),
                   c[1] + u * (2.0 * c[2] + 3.0 * u * c[3]),
                   2.0 * c[2] + 6.0 * u * c[3])


@wp.func
def reinterp_acc(p: float, v: float, a: float, ideal: wp.vec3, H: float, dt: float):
    """Commanded acceleration at t + dt of the quintic from actual (p, v, a) to ideal (P, V, A) at t + H."""
    E0 = ideal[0] - p - v * H - 0.5 * a * H * H
    E1 = ideal[1] - v - a * H
    E2 = ideal[2] - a
    H2 = H * H
    c3 = (10.0 * E0 - 4.0 * E1 * H + 0.5 * E2 * H2) / (H2 * H)
    c4 = (-15.0 * E0 + 7.0 * E1 * H - E2 * H2) / (H2 * H2)
    c5 = (6.0 * E0 - 3.0 * E1 * H + 0.5 * E2 * H2) / (H2 * H2 * H)
    return a + dt * (6.0 * c3 + dt * (12.0 * c4 + dt * 20.0 * c5))


@wp.kernel
def fit_keys_kernel(q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float), t: wp.array(dtype=float),
                    rows: wp.array(dtype=int), dofs: wp.array(dtype=int), qadr: wp.array(dtype=int),
                    counts: wp.array(dtype=int), keys: wp.array3d(dtype=float),
                    seg_t: wp.array3d(dtype=float), seg_c: wp.array3d(dtype=wp.vec4), seg_n: wp.array2d(dtype=int),
                    hold: wp.array2d(dtype=float), end_t: wp.array2d(dtype=float)):
    """New ideal trajectories for some instances and DOFs, fitted here (warpanim/splines.py is
    the float64 reference): the C2 cubic spline from each DOF's state now (its q, qd at time t)
    through its keys, at rest on the last (slopes by the Thomas algorithm; seg_c holds the sweep's
    intermediates until each segment's coefficients are written).

    Inputs: q [N, nq], qd [N, nv], t [N] (s); instances rows [n]; DOFs dofs [D], their qpos
    addresses qadr [D] and key counts K = counts [D] (1 ... W); keys [n, D, 2 W]: key times (s
    from now, increasing) [W], then values [W] (rad or m). Launched over [n, D]. Outputs, for
    instance i = rows[r] and DOF k = dofs[c]: seg_t[i, k, :K] (absolute s), seg_c[i, k, :K],
    seg_n[i, k] = K, hold[i, k] (the last value) and end_t[i, k] (its absolute time)."""
    r, c = wp.tid()
    W = keys.shape[2] // 2
    i = rows[r]
    k = dofs[c]
    K = counts[c]
    p0 = q[i, qadr[c]]
    v0 = qd[i, k]
    now = t[i]
    # interior slopes m_1..m_{K-1}; row j: h_j m_{j-1} + 2 (h_{j-1} + h_j) m_j + h_{j-1} m_{j+1} = r_j
    # forward sweep: (c', r') of row j kept in seg_c[i, k, j - 1][2, 3]
    cp = float(0.0)
    rp = float(0.0)
    ta = float(0.0)  # knots j - 1 and j: (ta, pa), (tb, pb)
    pa = p0
    tb = keys[r, c, 0]
    pb = keys[r, c, W]
    for j in range(1, K):
        tc = keys[r, c, j]
        pc = keys[r, c, W + j]
        h0 = tb - ta
        h1 = tc - tb
        rhs = 3.0 * (h1 * (pb - pa) / h0 + h0 * (pc - pb) / h1)
        lo = h1  # the coefficient of m_{j-1}
        if j == 1:
            rhs = rhs - lo * v0
            lo = 0.0
        den = 2.0 * (h0 + h1) - lo * cp
        cp = h0 / den
        rp = (rhs - lo * rp) / den
        seg_c[i, k, j - 1] = wp.vec4(0.0, 0.0, cp, rp)
        ta = tb
        pa = pb
        tb = tc
        pb = pc
    # back substitution: m_j kept in seg_c[i, k, j][1] (m_K = 0)
    m_next = float(0.0)
    for jj in range(K - 1):
        j = K - 1 - jj
        sweep = seg_c[i, k, j - 1]
        mj = sweep[3] - sweep[2] * m_next
        seg_c[i, k, j] = wp.vec4(0.0, mj, 0.0, 0.0)
        m_next = mj
    # the segments: a = p_s, b = m_s, c = (3 delta - 2 m_s - m_{s+1}) / h, d = (m_s + m_{s+1} - 2 delta) / h^2
    m0 = v0
    ta = float(0.0)
    pa = p0
    for s in range(K):
        tb = keys[r, c, s]
        pb = keys[r, c, W + s]
        m1 = float(0.0)
        if s + 1 < K:
            m1 = seg_c[i, k, s + 1][1]
        h = tb - ta
        delta = (pb - pa) / h
        seg_c[i, k, s] = wp.vec4(pa, m0, (3.0 * delta - 2.0 * m0 - m1) / h, (m0 + m1 - 2.0 * delta) / (h * h))
        seg_t[i, k, s] = now + ta
        m0 = m1
        ta = tb
        pa = pb
    seg_n[i, k] = K
    hold[i, k] = pa
    end_t[i, k] = now + ta
