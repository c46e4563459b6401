"""Spatial algebra in MuJoCo's convention, as Warp functions.

Spatial vectors are 6-vectors, rotation first: a motion [angular w; linear v], a force
[torque n; force f], all in world orientation about one reference point per tree (the
tree origin, see dynamics.py). A rigid body's spatial inertia about that point is kept as
(I, h, m): rotational inertia about the point (mat33, kg m^2), first moment h = m (com - point)
(vec3, kg m) and mass m (kg).
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def motion_cross(v: wp.spatial_vector, m: wp.spatial_vector):
    """v x m for motion vectors: [w x a; w x b + u x a] with v = [w; u], m = [a; b]."""
    w = wp.spatial_top(v)
    u = wp.spatial_bottom(v)
    a = wp.spatial_top(m)
    b = wp.spatial_bottom(m)
    return wp.spatial_vector(wp.cross(w, a), wp.cross(w, b) + wp.cross(u, a))


@wp.func
def force_cross(v: wp.spatial_vector, f: wp.spatial_vector):
    """v x* f for a motion v = [w; u] and a force f = [n; g]: [w x n + u x g; w x g]."""
    w = wp.spatial_top(v)
    u = wp.spatial_bottom(v)
    n = wp.spatial_top(f)
    g = wp.spatial_bottom(f)
    return wp.spatial_vector(wp.cross(w, n) + wp.cross(u, g), wp.cross(w, g))


@wp.func
def inertia_mul(I: wp.mat33, h: wp.vec3, m: float, v: wp.spatial_vector):
    """Spatial inertia (I, h, m) times motion v = [w; u]: the momentum [I w + h x u; m u - h x w]."""
    w = wp.spatial_top(v)
    u = wp.spatial_bottom(v)
    return wp.spatial_vector(I * w + wp.cross(h, u), m * u - wp.cross(h, w))


@wp.func
def solve_spd6(A: wp.spatial_matrix, b: wp.spatial_vector):
    """Solve A x = b for a symmetric positive definite 6x6 A (Cholesky)."""
    L = wp.spatial_matrix()
    for j in range(6):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = wp.sqrt(s)
        for r in range(j + 1, 6):
            t = A[r, j]
            for k in range(j):
                t -= L[r, k] * L[j, k]
            L[r, j] = t / L[j, j]
    y = wp.spatial_vector()
    for r in range(6):
        t = b[r]
        for k in range(r):
            t -= L[r, k] * y[k]
        y[r] = t / L[r, r]
    x = wp.spatial_vector()
    for rr in range(6):
        r = 5 - rr
        t = y[r]
        for k in range(r + 1, 6):
            t -= L[k, r] * x[k]
        x[r] = t / L[r, r]
    return x
