"""Outcomes of a take, accumulated on the device by every step since the last ``set_state``:
centre-of-mass height statistics, the horizontal path of the centre of mass, muscle use and
muscle work. Read on the host by ``Simulation.outcomes()``.

One row of ``outcomes`` [N, NOUT] per instance; its columns (float32, SI):
"""

import warp as wp

from .dynamics import FREE, Data, Model

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

COM_Z_MIN = wp.constant(0)  # m, lowest centre-of-mass height
COM_Z_MAX = wp.constant(1)  # m, highest
COM_Z_SUM = wp.constant(2)  # m, sum over samples (mean = sum / samples)
PATH = wp.constant(3)  # m, horizontal path length of the centre of mass
COM_X = wp.constant(4)  # m, centre of mass now (x, y, z)
START_X = wp.constant(7)  # m, centre of mass at the start (x, y)
USE_PEAK = wp.constant(9)  # highest strain of any muscle, in [0, 1]
USE_SUM = wp.constant(10)  # sum over steps of the mean active strain over the actuated DOFs
WORK = wp.constant(11)  # J, muscle work sum |tau qd| dt (positive and negative)
SAMPLES = wp.constant(12)  # steps accumulated
RATE_PEAK = wp.constant(13)  # fastest strain change of any muscle in a step, share of its rise / fall rate
NOUT = 14


@wp.func
def com(m: Model, d: Data, i: int):
    """Centre of mass of instance i (world, m) from the kinematics in d."""
    v = i % m.nvariant
    s = wp.vec3(0.0)
    mass = float(0.0)
    for b in range(1, m.nbody):
        s = s + m.body_mass[v, b] * d.xipos[b, i]
        mass = mass + m.body_mass[v, b]
    return s / mass


@wp.func
def outcomes_start(m: Model, d: Data, i: int, out: wp.array2d(dtype=float)):
    """A new take: the counters at 0, the centre of mass where it is now."""
    c = com(m, d, i)
    for k in range(NOUT):
        out[i, k] = 0.0
    out[i, COM_Z_MIN] = c[2]
    out[i, COM_Z_MAX] = c[2]
    for k in range(3):
        out[i, COM_X + k] = c[k]
    out[i, START_X] = c[0]
    out[i, START_X + 1] = c[1]


@wp.func
def outcomes_muscles(m: Model, i: int, qd: wp.array2d(dtype=float), tau: wp.array2d(dtype=float),
                     strain: wp.array3d(dtype=float), rate: float, dt: float, out: wp.array2d(dtype=float)):
    """Muscle use and work of this step's forces tau at velocities qd; ``rate``: this step's
    fastest strain change (share of its rise / fall rate)."""
    use = float(0.0)
    peak = out[i, USE_PEAK]
    work = float(0.0)
    n = int(0)
    for k in range(m.nv):
        if m.jnt_type[m.dof_jnt[k]] != FREE:
            s = wp.max(strain[i, k, 0], strain[i, k, 1])
            use = use + s
            peak = wp.max(peak, s)
            work = work + wp.abs(tau[i, k] * qd[i, k]) * dt
            n = n + 1
    out[i, USE_PEAK] = peak
    out[i, RATE_PEAK] = wp.max(out[i, RATE_PEAK], rate)
    out[i, USE_SUM] = out[i, USE_SUM] + use / float(wp.max(n, 1))
    out[i, WORK] = out[i, WORK] + work


@wp.func
def outcomes_com(m: Model, d: Data, i: int, out: wp.array2d(dtype=float)):
    """Centre-of-mass statistics of the state whose kinematics d holds."""
    c = com(m, d, i)
    out[i, COM_Z_MIN] = wp.min(out[i, COM_Z_MIN], c[2])
    out[i, COM_Z_MAX] = wp.max(out[i, COM_Z_MAX], c[2])
    out[i, COM_Z_SUM] = out[i, COM_Z_SUM] + c[2]
    dx = c[0] - out[i, COM_X]
    dy = c[1] - out[i, COM_X + 1]
    out[i, PATH] = out[i, PATH] + wp.sqrt(dx * dx + dy * dy)
    for k in range(3):
        out[i, COM_X + k] = c[k]
    out[i, SAMPLES] = out[i, SAMPLES] + 1.0
