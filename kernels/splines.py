"""Ideal trajectories: piecewise cubic splines per instance and DOF, and the re-interpolation.

A DOF's ideal trajectory is ``n`` cubic segments; segment s starts at absolute time
``seg_t[i, k, s]`` (s) with coefficients (a, b, c, d) in the local time u = t - seg_t:
p = a + b u + c u^2 + d u^3. Before the first segment and with no segments the DOF holds
``hold`` at rest; past ``end_t`` it is the last key (= ``hold``) at rest (DESIGN.md step 6).

``reinterp_acc`` is DESIGN.md step 6: the quintic that starts from the actual p, p', p''
and ends on the ideal P, P', P'' at the preview time H; its second derivative at dt is
the acceleration commanded for the next step.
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
