"""Semi-implicit Euler integration in MuJoCo's qpos / qvel layout.

qd += dt qdd, then q += dt qd; a free joint's orientation is rotated by its body-frame
angular velocity over dt (the exponential map, as MuJoCo's mj_integratePos) and stays unit.
"""

import warp as wp

from .dynamics import FREE, Data, Model, forward

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def integrate(m: Model, i: int, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
              qdd: wp.array2d(dtype=float), dt: float):
    """Advance q [N, nq] and qd [N, nv] of instance i by dt (s) with accelerations qdd [N, nv]."""
    for k in range(m.nv):
        qd[i, k] = qd[i, k] + dt * qdd[i, k]
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        da = m.jnt_dofadr[j]
        if m.jnt_type[j] == FREE:
            for k in range(3):
                q[i, a + k] = q[i, a + k] + dt * qd[i, da + k]
            w = wp.vec3(qd[i, da + 3], qd[i, da + 4], qd[i, da + 5])
            angle = wp.length(w) * dt
            rot = wp.quat(q[i, a + 4], q[i, a + 5], q[i, a + 6], q[i, a + 3])
            if angle > 0.0:
                rot = rot * wp.quat_from_axis_angle(wp.normalize(w), angle)
            rot = wp.normalize(rot)
            q[i, a + 3] = rot[3]
            q[i, a + 4] = rot[0]
            q[i, a + 5] = rot[1]
            q[i, a + 6] = rot[2]
        else:
            q[i, a] = q[i, a] + dt * qd[i, da]


@wp.kernel
def passive_step_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                        xfrc: wp.array3d(dtype=float), with_xfrc: int, qdd: wp.array2d(dtype=float), dt: float):
    """One step of the unactuated character (gravity, damping, springs, xfrc; no contact yet):
    q, qd updated in place, qdd [N, nv] the accelerations used."""
    i = wp.tid()
    forward(m, d, i, q, qd, qdd, 0, xfrc, with_xfrc, qdd)
    integrate(m, i, q, qd, qdd, dt)
