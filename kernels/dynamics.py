"""Batched articulated-body dynamics of one character, one Warp thread per instance.

The algorithms follow Featherstone (Rigid Body Dynamics Algorithms, 2008) in MuJoCo's
formulation, so every quantity matches MuJoCo for the same MJCF:

* ``kinematics``: body frames (MuJoCo's mj_kinematics), motion subspaces ``cdof`` and body
  inertias ``cinert``, all in world orientation about each tree's *origin* (the free root's
  position, or the fixed root's anchor): MuJoCo uses the subtree CoM instead; any point
  gives the same joint-space results, and one near the character keeps float32 accurate.
* ``com_velocity``: body velocities ``cvel`` and ``cdof_dot`` (MuJoCo's mj_comVel).
* ``rne``: recursive Newton-Euler inverse dynamics with gravity, external forces, armature,
  damping and springs: tau = M qdd + c(q, qd) - passive(q, qd) - J^T f_ext.
* ``mass_matrix``: composite rigid bodies (CRBA) into tree-sparse storage: row k holds
  M[k, j] for j = k, parent(k), parent(parent(k)), ... (``dof_madr``, ``dof_mnnz``, ``m_col``).
* ``factor`` / ``solve``: M = L^T D L without fill-in on that pattern (Featherstone's LTDL).
* ``hybrid``: free roots unactuated, joint accelerations given: root accelerations and joint
  torques from one RNEA, the 6x6 root block and the composite inertias.

Layout: model arrays are per body / joint / DOF (variant arrays [V, ...], instance i uses
variant i % V); scratch arrays in ``Data`` are indexed [element, instance], element-major in
memory on CUDA (coalesced) and instance-major on the CPU (``make_data``); inputs and outputs
are [instance, ...] as in the public API.
"""

import numpy as np
import warp as wp

from .spatial import force_cross, inertia_mul, motion_cross, solve_spd6

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

FREE = wp.constant(0)
SLIDE = wp.constant(2)
HINGE = wp.constant(3)


@wp.struct
class Model:
    """Immutable character model on the device (see warpanim.character.Character for units)."""

    nbody: int  # including the world body 0
    njnt: int
    nv: int
    nvariant: int
    gravity: wp.vec3
    body_parent: wp.array(dtype=int)
    body_root: wp.array(dtype=int)
    body_jntadr: wp.array(dtype=int)
    body_jntnum: wp.array(dtype=int)
    body_dofadr: wp.array(dtype=int)
    body_dofnum: wp.array(dtype=int)
    body_quat: wp.array(dtype=wp.quat)
    body_iquat: wp.array(dtype=wp.quat)
    body_pos: wp.array2d(dtype=wp.vec3)  # [V, nbody]
    body_ipos: wp.array2d(dtype=wp.vec3)  # [V, nbody]
    body_mass: wp.array2d(dtype=float)  # [V, nbody]
    body_inertia: wp.array2d(dtype=wp.vec3)  # [V, nbody]
    jnt_type: wp.array(dtype=int)
    jnt_qposadr: wp.array(dtype=int)
    jnt_dofadr: wp.array(dtype=int)
    jnt_pos: wp.array2d(dtype=wp.vec3)  # [V, njnt]
    jnt_axis: wp.array(dtype=wp.vec3)
    jnt_stiffness: wp.array2d(dtype=float)  # [V, njnt]
    dof_body: wp.array(dtype=int)
    dof_jnt: wp.array(dtype=int)
    dof_armature: wp.array2d(dtype=float)  # [V, nv]
    dof_damping: wp.array2d(dtype=float)  # [V, nv]
    dof_madr: wp.array(dtype=int)  # start of row k of the sparse mass matrix
    dof_mnnz: wp.array(dtype=int)  # length of row k: depth of DOF k + 1
    m_col: wp.array(dtype=int)  # column (ancestor DOF) of each stored entry
    qpos0: wp.array(dtype=float)
    qpos_spring: wp.array(dtype=float)
    nsp: int  # support points
    sp_body: wp.array(dtype=int)
    sp_pos: wp.array2d(dtype=wp.vec3)  # [V, nsp] centre in the body frame, m
    sp_radius: wp.array2d(dtype=float)  # [V, nsp] m
    body_scale: wp.array(dtype=float)  # [V] each variant's uniform scale (Character.with_variants)


@wp.struct
class Data:
    """Per-batch scratch, [element, instance]."""

    xpos: wp.array2d(dtype=wp.vec3)  # [nbody, N] body frame origin, world, m
    xquat: wp.array2d(dtype=wp.quat)  # [nbody, N] body frame orientation, world (Warp xyzw)
    xipos: wp.array2d(dtype=wp.vec3)  # [nbody, N] centre of mass, world, m
    xorigin: wp.array2d(dtype=wp.vec3)  # [nbody, N] tree origin, set at each tree's root body
    cinert_I: wp.array2d(dtype=wp.mat33)  # [nbody, N] body inertia about the tree origin
    cinert_h: wp.array2d(dtype=wp.vec3)
    cinert_m: wp.array2d(dtype=float)
    crb_I: wp.array2d(dtype=wp.mat33)  # [nbody, N] composite (subtree) inertia
    crb_h: wp.array2d(dtype=wp.vec3)
    crb_m: wp.array2d(dtype=float)
    cdof: wp.array2d(dtype=wp.spatial_vector)  # [nv, N] motion subspace of each DOF
    cdof_dot: wp.array2d(dtype=wp.spatial_vector)  # [nv, N]
    cvel: wp.array2d(dtype=wp.spatial_vector)  # [nbody, N]
    cacc: wp.array2d(dtype=wp.spatial_vector)  # [nbody, N]
    cfrc: wp.array2d(dtype=wp.spatial_vector)  # [nbody, N]
    M: wp.array2d(dtype=float)  # [nnz, N] sparse mass matrix, then its L^T D L factor
    vec: wp.array2d(dtype=float)  # [nv, N] generalized-force / acceleration work vector
    jac: wp.array2d(dtype=float)  # [nv, N] a point's Jacobian along a direction (contact_damping)


@wp.func
def tree_origin(m: Model, i: int, v: int, q: wp.array2d(dtype=float), root: int):
    """Reference point of a tree: the free root's position, else the root body's anchor."""
    o = m.body_pos[v, root]
    if m.body_jntnum[root] > 0:
        ja = m.body_jntadr[root]
        if m.jnt_type[ja] == FREE:
            a = m.jnt_qposadr[ja]
            o = wp.vec3(q[i, a], q[i, a + 1], q[i, a + 2])
    return o


@wp.func
def kinematics(m: Model, d: Data, i: int, q: wp.array2d(dtype=float)):
    """Body frames, cdof and cinert of instance i from q [N, nq]."""
    body_kinematics(m, d, i, q, 1)


@wp.func
def body_frames(m: Model, d: Data, i: int, q: wp.array2d(dtype=float)):
    """Body frames (xpos, xquat, xipos, xorigin) of instance i from q [N, nq], without the motion
    subspaces and inertias of ``kinematics``: for the kernels that need where the bodies are."""
    body_kinematics(m, d, i, q, 0)


@wp.func
def body_kinematics(m: Model, d: Data, i: int, q: wp.array2d(dtype=float), motion: int):
    """Body frames of instance i from q [N, nq]; and, where ``motion`` is set, cdof and cinert."""
    v = i % m.nvariant
    d.xpos[0, i] = wp.vec3(0.0)
    d.xquat[0, i] = wp.quat_identity()
    for b in range(1, m.nbody):
        p = m.body_parent[b]
        root = m.body_root[b]
        if p == 0:
            d.xorigin[b, i] = tree_origin(m, i, v, q, b)
        c = d.xorigin[root, i]
        ja = m.body_jntadr[b]
        jn = m.body_jntnum[b]
        free = False
        if jn > 0:
            if m.jnt_type[ja] == FREE:
                free = True
        pos = wp.vec3(0.0)
        rot = wp.quat_identity()
        if free:
            a = m.jnt_qposadr[ja]
            da = m.jnt_dofadr[ja]
            pos = wp.vec3(q[i, a], q[i, a + 1], q[i, a + 2])
            rot = wp.normalize(wp.quat(q[i, a + 4], q[i, a + 5], q[i, a + 6], q[i, a + 3]))
            if motion:
                for k in range(3):
                    e = wp.vec3(0.0)
                    e[k] = 1.0
                    d.cdof[da + k, i] = wp.spatial_vector(wp.vec3(0.0), e)
                    ax = wp.quat_rotate(rot, e)  # angular velocity is in the body frame
                    d.cdof[da + 3 + k, i] = wp.spatial_vector(ax, wp.cross(ax, c - pos))
        else:
            pos = d.xpos[p, i] + wp.quat_rotate(d.xquat[p, i], m.body_pos[v, b])
            rot = d.xquat[p, i] * m.body_quat[b]
            for j in range(ja, ja + jn):
                jp = m.jnt_pos[v, j]
                anchor = pos + wp.quat_rotate(rot, jp)
                axis = wp.quat_rotate(rot, m.jnt_axis[j])
                a = m.jnt_qposadr[j]
                da = m.jnt_dofadr[j]
                x = q[i, a] - m.qpos0[a]
                if m.jnt_type[j] == HINGE:
                    rot = rot * wp.quat_from_axis_angle(m.jnt_axis[j], x)
                    pos = anchor - wp.quat_rotate(rot, jp)
                    if motion:
                        d.cdof[da, i] = wp.spatial_vector(axis, wp.cross(axis, c - anchor))
                else:
                    pos = pos + axis * x
                    if motion:
                        d.cdof[da, i] = wp.spatial_vector(wp.vec3(0.0), axis)
            rot = wp.normalize(rot)
        d.xpos[b, i] = pos
        d.xquat[b, i] = rot
        ipos = pos + wp.quat_rotate(rot, m.body_ipos[v, b])
        d.xipos[b, i] = ipos
        if motion == 0:
            continue
        mass = m.body_mass[v, b]
        R = wp.quat_to_matrix(rot * m.body_iquat[b])
        r = ipos - c
        d.cinert_I[b, i] = R * wp.diag(m.body_inertia[v, b]) * wp.transpose(R) + mass * (
            wp.dot(r, r) * wp.identity(n=3, dtype=float) - wp.outer(r, r))
        d.cinert_h[b, i] = mass * r
        d.cinert_m[b, i] = mass


@wp.func
def com_velocity(m: Model, d: Data, i: int, qd: wp.array2d(dtype=float)):
    """Body velocities cvel and cdof_dot = cvel x cdof, as MuJoCo's mj_comVel."""
    d.cvel[0, i] = wp.spatial_vector()
    for b in range(1, m.nbody):
        cv = d.cvel[m.body_parent[b], i]
        ja = m.body_jntadr[b]
        for j in range(ja, ja + m.body_jntnum[b]):
            da = m.jnt_dofadr[j]
            if m.jnt_type[j] == FREE:
                for k in range(3):
                    d.cdof_dot[da + k, i] = wp.spatial_vector()
                    cv = cv + d.cdof[da + k, i] * qd[i, da + k]
                for k in range(3, 6):
                    d.cdof_dot[da + k, i] = motion_cross(cv, d.cdof[da + k, i])
                for k in range(3, 6):
                    cv = cv + d.cdof[da + k, i] * qd[i, da + k]
            else:
                d.cdof_dot[da, i] = motion_cross(cv, d.cdof[da, i])
                cv = cv + d.cdof[da, i] * qd[i, da]
        d.cvel[b, i] = cv


@wp.func
def rne(m: Model, d: Data, i: int, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
        qdd: wp.array2d(dtype=float), with_qdd: int, xfrc: wp.array3d(dtype=float), with_xfrc: int):
    """d.vec[:, i] = M qdd + c - passive - J^T xfrc (qdd taken as 0 unless with_qdd).

    xfrc [N, nbody-1, 6]: force (N) and torque (N m) in world coordinates at each body's CoM,
    as MuJoCo's xfrc_applied (world body excluded).
    """
    v = i % m.nvariant
    d.cacc[0, i] = wp.spatial_vector(wp.vec3(0.0), -m.gravity)
    for b in range(1, m.nbody):
        acc = d.cacc[m.body_parent[b], i]
        da = m.body_dofadr[b]
        for k in range(da, da + m.body_dofnum[b]):
            acc = acc + d.cdof_dot[k, i] * qd[i, k]
            if with_qdd:
                acc = acc + d.cdof[k, i] * qdd[i, k]
        d.cacc[b, i] = acc
        I = d.cinert_I[b, i]
        h = d.cinert_h[b, i]
        mass = d.cinert_m[b, i]
        cv = d.cvel[b, i]
        f = inertia_mul(I, h, mass, acc) + force_cross(cv, inertia_mul(I, h, mass, cv))
        if with_xfrc:
            F = wp.vec3(xfrc[i, b - 1, 0], xfrc[i, b - 1, 1], xfrc[i, b - 1, 2])
            T = wp.vec3(xfrc[i, b - 1, 3], xfrc[i, b - 1, 4], xfrc[i, b - 1, 5])
            r = d.xipos[b, i] - d.xorigin[m.body_root[b], i]
            f = f - wp.spatial_vector(T + wp.cross(r, F), F)
        d.cfrc[b, i] = f
    for b in range(m.nbody - 1, 0, -1):
        p = m.body_parent[b]
        if p > 0:
            d.cfrc[p, i] = d.cfrc[p, i] + d.cfrc[b, i]
    for k in range(m.nv):
        t = wp.dot(d.cdof[k, i], d.cfrc[m.dof_body[k], i]) + m.dof_damping[v, k] * qd[i, k]
        if with_qdd:
            t += m.dof_armature[v, k] * qdd[i, k]
        j = m.dof_jnt[k]
        if m.jnt_type[j] != FREE:
            a = m.jnt_qposadr[j]
            t += m.jnt_stiffness[v, j] * (q[i, a] - m.qpos_spring[a])
        d.vec[k, i] = t


@wp.func
def composite_inertia(m: Model, d: Data, i: int):
    """crb[b] = inertia of the subtree rooted at body b."""
    for b in range(1, m.nbody):
        d.crb_I[b, i] = d.cinert_I[b, i]
        d.crb_h[b, i] = d.cinert_h[b, i]
        d.crb_m[b, i] = d.cinert_m[b, i]
    for b in range(m.nbody - 1, 0, -1):
        p = m.body_parent[b]
        if p > 0:
            d.crb_I[p, i] = d.crb_I[p, i] + d.crb_I[b, i]
            d.crb_h[p, i] = d.crb_h[p, i] + d.crb_h[b, i]
            d.crb_m[p, i] = d.crb_m[p, i] + d.crb_m[b, i]


@wp.func
def mass_matrix(m: Model, d: Data, i: int):
    """Sparse M (armature included) into d.M from the composite inertias (CRBA); needs
    composite_inertia of this q."""
    v = i % m.nvariant
    for k in range(m.nv):
        b = m.dof_body[k]
        F = inertia_mul(d.crb_I[b, i], d.crb_h[b, i], d.crb_m[b, i], d.cdof[k, i])
        adr = m.dof_madr[k]
        for p in range(m.dof_mnnz[k]):
            d.M[adr + p, i] = wp.dot(d.cdof[m.m_col[adr + p], i], F)
        d.M[adr, i] = d.M[adr, i] + m.dof_armature[v, k]


@wp.func
def factor(m: Model, d: Data, i: int):
    """In place: d.M = L^T D L, D on the diagonal entries, L (unit lower) below (Featherstone 6.3)."""
    for kk in range(m.nv):
        k = m.nv - 1 - kk
        ak = m.dof_madr[k]
        nk = m.dof_mnnz[k]
        inv_dk = 1.0 / d.M[ak, i]
        for p in range(1, nk):
            a = d.M[ak + p, i] * inv_dk
            ai = m.dof_madr[m.m_col[ak + p]]
            for r in range(nk - p):  # row i is row k shifted by p
                d.M[ai + r, i] = d.M[ai + r, i] - a * d.M[ak + p + r, i]
            d.M[ak + p, i] = a


@wp.func
def solve(m: Model, d: Data, i: int):
    """In place: d.vec = M^-1 d.vec with the factor from ``factor``."""
    for kk in range(m.nv):
        k = m.nv - 1 - kk
        ak = m.dof_madr[k]
        x = d.vec[k, i]
        for p in range(1, m.dof_mnnz[k]):
            c = m.m_col[ak + p]
            d.vec[c, i] = d.vec[c, i] - d.M[ak + p, i] * x
    for k in range(m.nv):
        d.vec[k, i] = d.vec[k, i] / d.M[m.dof_madr[k], i]
    for k in range(m.nv):
        ak = m.dof_madr[k]
        x = d.vec[k, i]
        for p in range(1, m.dof_mnnz[k]):
            x -= d.M[ak + p, i] * d.vec[m.m_col[ak + p], i]
        d.vec[k, i] = x


@wp.func
def forward(m: Model, d: Data, i: int, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
            tau: wp.array2d(dtype=float), with_tau: int, xfrc: wp.array3d(dtype=float), with_xfrc: int,
            qdd: wp.array2d(dtype=float)):
    """qdd [N, nv] = M^-1 (tau - c + passive + J^T xfrc), tau taken as 0 unless with_tau."""
    kinematics(m, d, i, q)
    com_velocity(m, d, i, qd)
    composite_inertia(m, d, i)
    accelerations(m, d, i, q, qd, tau, with_tau, xfrc, with_xfrc, qdd, tau, 0.0, xfrc, 0)


@wp.func
def point_motion(cdof: wp.spatial_vector, r: wp.vec3):
    """Velocity (m/s) of a point at r (world, from its tree's origin) per unit velocity of a DOF
    whose motion subspace is cdof: a column of the point's Jacobian."""
    return wp.spatial_bottom(cdof) + wp.cross(wp.spatial_top(cdof), r)


@wp.func
def contact_damping(m: Model, d: Data, i: int, cdamp: wp.array3d(dtype=float), h: float):
    """d.M += h J^T c n n^T J over the support points that touch: each point's normal contact
    damping c (N s/m) along the surface normal n (cdamp [N, nsp, 7], kernels/contact.py) made
    implicit over a step of h s, so that the damper stays stable on a light segment (a toe
    about the ankle has an effective mass of a few hundred grams) at any c h / m. J's non-zeros
    are the DOFs on the point's path to the root, so J^T J keeps M's tree sparsity (every pair
    of them is a DOF and one of its ancestors). Needs mass_matrix of this q."""
    for s in range(m.nsp):
        c = cdamp[i, s, 6]
        b = m.sp_body[s]
        while b > 0 and m.body_dofnum[b] == 0:  # welded bodies move with their parent's DOFs
            b = m.body_parent[b]
        if c > 0.0 and b > 0:
            n = wp.vec3(cdamp[i, s, 3], cdamp[i, s, 4], cdamp[i, s, 5])
            r = wp.vec3(cdamp[i, s, 0], cdamp[i, s, 1], cdamp[i, s, 2]) - d.xorigin[m.body_root[b], i]
            last = m.body_dofadr[b] + m.body_dofnum[b] - 1
            al = m.dof_madr[last]
            for a in range(m.dof_mnnz[last]):  # n . J on the path
                ka = m.m_col[al + a]
                d.jac[ka, i] = wp.dot(n, point_motion(d.cdof[ka, i], r))
            for a in range(m.dof_mnnz[last]):  # each DOF on the path with its ancestors
                ka = m.m_col[al + a]
                ja = h * c * d.jac[ka, i]
                ak = m.dof_madr[ka]
                for e in range(m.dof_mnnz[ka]):
                    d.M[ak + e, i] = d.M[ak + e, i] + ja * d.jac[m.m_col[ak + e], i]


@wp.func
def accelerations(m: Model, d: Data, i: int, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                  tau: wp.array2d(dtype=float), with_tau: int, xfrc: wp.array3d(dtype=float), with_xfrc: int,
                  qdd: wp.array2d(dtype=float), damp: wp.array2d(dtype=float), h: float,
                  cdamp: wp.array3d(dtype=float), with_cdamp: int):
    """``forward`` after kinematics, com_velocity and composite_inertia of this q, qd. With
    h > 0, tau's damping damp [N, nv] (-d tau / d qd) is made implicit over a step of h s:
    (M + h diag(damp)) qdd = tau - c + ..., as MuJoCo's implicit damping; and with with_cdamp,
    the contact's normal damping too (contact_damping); h = 0: plain M."""
    rne(m, d, i, q, qd, qdd, 0, xfrc, with_xfrc)
    for k in range(m.nv):
        t = -d.vec[k, i]
        if with_tau:
            t += tau[i, k]
        d.vec[k, i] = t
    mass_matrix(m, d, i)
    if h > 0.0:
        for k in range(m.nv):
            d.M[m.dof_madr[k], i] = d.M[m.dof_madr[k], i] + h * damp[i, k]
        if with_cdamp:
            contact_damping(m, d, i, cdamp, h)
    factor(m, d, i)
    solve(m, d, i)
    for k in range(m.nv):
        qdd[i, k] = d.vec[k, i]


@wp.func
def free_root_dof(m: Model, root: int):
    """First DOF of the free joint of a tree's root body, or -1 for a fixed base."""
    if m.body_jntnum[root] > 0:
        ja = m.body_jntadr[root]
        if m.jnt_type[ja] == FREE:
            return m.jnt_dofadr[ja]
    return -1


@wp.func
def hybrid(m: Model, d: Data, i: int, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
           qdd: wp.array2d(dtype=float), xfrc: wp.array3d(dtype=float), with_xfrc: int,
           tau: wp.array2d(dtype=float)):
    """Free roots unactuated: given the joint rows of qdd [N, nv], fill its root rows with the
    root accelerations and tau [N, nv] with the joint forces (root rows 0). Needs kinematics
    and com_velocity; qdd's root rows are overwritten."""
    v = i % m.nvariant
    for b in range(1, m.nbody):
        if m.body_parent[b] == 0:
            da = free_root_dof(m, b)
            if da >= 0:
                for k in range(6):
                    qdd[i, da + k] = 0.0
    rne(m, d, i, q, qd, qdd, 1, xfrc, with_xfrc)
    composite_inertia(m, d, i)
    for b in range(1, m.nbody):
        if m.body_parent[b] == 0:
            da = free_root_dof(m, b)
            if da >= 0:
                A = wp.spatial_matrix()
                rhs = wp.spatial_vector()
                for k in range(6):
                    F = inertia_mul(d.crb_I[b, i], d.crb_h[b, i], d.crb_m[b, i], d.cdof[da + k, i])
                    for l in range(6):
                        A[l, k] = wp.dot(d.cdof[da + l, i], F)
                    A[k, k] = A[k, k] + m.dof_armature[v, da + k]
                    rhs[k] = -d.vec[da + k, i]
                x = solve_spd6(A, rhs)
                acc = wp.spatial_vector()
                for k in range(6):
                    qdd[i, da + k] = x[k]
                    acc = acc + d.cdof[da + k, i] * x[k]
                d.cacc[b, i] = acc  # the root's spatial acceleration, shared by its whole tree
    for k in range(m.nv):
        b = m.dof_body[k]
        root = m.body_root[b]
        da = free_root_dof(m, root)
        t = d.vec[k, i]
        if da >= 0:
            if k < da + 6:
                t = 0.0
            else:
                t += wp.dot(d.cdof[k, i], inertia_mul(d.crb_I[b, i], d.crb_h[b, i], d.crb_m[b, i], d.cacc[root, i]))
        tau[i, k] = t


# ----------------------------------------------------------------------------------- kernels


@wp.func
def _com(m: Model, d: Data, i: int):
    """The centre of mass of all bodies of instance i (world, m), from its body frames."""
    v = i % m.nvariant
    c = wp.vec3(0.0)
    total = float(0.0)
    for b in range(1, m.nbody):
        c += m.body_mass[v, b] * d.xipos[b, i]
        total += m.body_mass[v, b]
    return c / wp.max(total, 1e-12)


@wp.func
def _com_vel(m: Model, d: Data, i: int):
    """The velocity of the centre of mass of all bodies of instance i (world, m/s), from cvel:
    each body's mass times the velocity of its own CoM."""
    v = i % m.nvariant
    c = wp.vec3(0.0)
    total = float(0.0)
    for b in range(1, m.nbody):
        cv = d.cvel[b, i]
        r = d.xipos[b, i] - d.xorigin[m.body_root[b], i]
        c += m.body_mass[v, b] * (wp.spatial_bottom(cv) + wp.cross(wp.spatial_top(cv), r))
        total += m.body_mass[v, b]
    return c / wp.max(total, 1e-12)


@wp.func
def _write_frames(m: Model, d: Data, i: int, out: wp.array3d(dtype=float)):
    """out[i] [nbody-1, 7]: world position and wxyz quaternion of each body (world excluded)."""
    for b in range(1, m.nbody):
        p = d.xpos[b, i]
        r = d.xquat[b, i]
        out[i, b - 1, 0] = p[0]
        out[i, b - 1, 1] = p[1]
        out[i, b - 1, 2] = p[2]
        out[i, b - 1, 3] = r[3]
        out[i, b - 1, 4] = r[0]
        out[i, b - 1, 5] = r[1]
        out[i, b - 1, 6] = r[2]


@wp.kernel
def centre_of_mass_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), out: wp.array2d(dtype=float)):
    """out [N, 3]: the centre of mass of all bodies, world, m (MuJoCo's subtree_com of the world)."""
    i = wp.tid()
    body_frames(m, d, i, q)
    c = _com(m, d, i)
    for k in range(3):
        out[i, k] = c[k]


@wp.kernel
def centre_of_mass_velocity_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                                   out: wp.array2d(dtype=float)):
    """out [N, 3]: the velocity of the centre of mass of all bodies, world, m/s (MuJoCo's
    subtree_linvel of the world)."""
    i = wp.tid()
    kinematics(m, d, i, q)
    com_velocity(m, d, i, qd)
    c = _com_vel(m, d, i)
    for k in range(3):
        out[i, k] = c[k]


@wp.kernel
def forward_kinematics_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), out: wp.array3d(dtype=float)):
    """out [N, nbody-1, 7]: world position and wxyz quaternion of each body (world excluded)."""
    i = wp.tid()
    body_frames(m, d, i, q)
    _write_frames(m, d, i, out)


@wp.kernel
def body_motion_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                       frames: wp.array3d(dtype=float), com: wp.array2d(dtype=float)):
    """frames [N, nbody-1, 7] as forward_kinematics_kernel writes them; com [N, 6]: the centre of
    mass of all bodies (m) and its velocity (m/s), world."""
    i = wp.tid()
    kinematics(m, d, i, q)
    com_velocity(m, d, i, qd)
    _write_frames(m, d, i, frames)
    c = _com(m, d, i)
    w = _com_vel(m, d, i)
    for k in range(3):
        com[i, k] = c[k]
        com[i, 3 + k] = w[k]


@wp.kernel
def inverse_dynamics_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                            qdd: wp.array2d(dtype=float), xfrc: wp.array3d(dtype=float), with_xfrc: int,
                            tau: wp.array2d(dtype=float)):
    """tau [N, nv] = M qdd + c - passive - J^T xfrc."""
    i = wp.tid()
    kinematics(m, d, i, q)
    com_velocity(m, d, i, qd)
    rne(m, d, i, q, qd, qdd, 1, xfrc, with_xfrc)
    for k in range(m.nv):
        tau[i, k] = d.vec[k, i]


@wp.kernel
def mass_matrix_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), out: wp.array3d(dtype=float)):
    """out [N, nv, nv]: the dense, symmetric mass matrix (out must be zeroed)."""
    i = wp.tid()
    kinematics(m, d, i, q)
    composite_inertia(m, d, i)
    mass_matrix(m, d, i)
    for k in range(m.nv):
        adr = m.dof_madr[k]
        for p in range(m.dof_mnnz[k]):
            j = m.m_col[adr + p]
            out[i, k, j] = d.M[adr + p, i]
            out[i, j, k] = d.M[adr + p, i]


@wp.kernel
def forward_dynamics_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                            tau: wp.array2d(dtype=float), xfrc: wp.array3d(dtype=float), with_xfrc: int,
                            qdd: wp.array2d(dtype=float)):
    """qdd [N, nv] = M^-1 (tau - c + passive + J^T xfrc)."""
    forward(m, d, wp.tid(), q, qd, tau, 1, xfrc, with_xfrc, qdd)


@wp.kernel
def hybrid_dynamics_kernel(m: Model, d: Data, q: wp.array2d(dtype=float), qd: wp.array2d(dtype=float),
                           qdd: wp.array2d(dtype=float), xfrc: wp.array3d(dtype=float), with_xfrc: int,
                           tau: wp.array2d(dtype=float)):
    i = wp.tid()
    kinematics(m, d, i, q)
    com_velocity(m, d, i, qd)
    hybrid(m, d, i, q, qd, qdd, xfrc, with_xfrc, tau)


# ------------------------------------------------------------------------------ host side


def sparsity(dof_parent: np.ndarray):
    """Rows of the tree-sparse mass matrix: (madr, mnnz, col) for DOF parents [nv] (-1 = none)."""
    cols, madr, mnnz = [], [], []
    for k in range(len(dof_parent)):
        row, j = [], k
        while j >= 0:
            row.append(j)
            j = int(dof_parent[j])
        madr.append(len(cols))
        mnnz.append(len(row))
        cols += row
    return np.array(madr, np.int32), np.array(mnnz, np.int32), np.array(cols, np.int32)


def _quat_xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(q_wxyz)[..., [1, 2, 3, 0]], np.float32)


def make_model(ch, device) -> Model:
    """Upload a Character's arrays to a Warp device as a Model struct."""
    f32 = lambda a, dt=float: wp.array(np.ascontiguousarray(a, np.float32), dtype=dt, device=device)  # noqa
    i32 = lambda a: wp.array(np.ascontiguousarray(a, np.int32), dtype=int, device=device)  # noqa: E731
    nbody = len(ch.body_parent)
    dof_body = np.asarray(ch.dof_body)
    dofadr = np.array([np.argmax(dof_body == b) if np.any(dof_body == b) else 0 for b in range(nbody)])
    dofnum = np.bincount(dof_body, minlength=nbody)
    madr, mnnz, col = sparsity(ch.dof_parent)
    m = Model()
    m.nbody, m.njnt, m.nv, m.nvariant = nbody, len(ch.jnt_type), ch.nv, ch.num_variants
    m.gravity = wp.vec3(*np.asarray(ch.gravity, np.float32))
    m.body_parent, m.body_root = i32(ch.body_parent), i32(ch.body_root)
    m.body_jntadr, m.body_jntnum = i32(ch.body_jntadr), i32(ch.body_jntnum)
    m.body_dofadr, m.body_dofnum = i32(dofadr), i32(dofnum)
    m.body_quat, m.body_iquat = f32(_quat_xyzw(ch.body_quat), wp.quat), f32(_quat_xyzw(ch.body_iquat), wp.quat)
    m.body_pos, m.body_ipos = f32(ch.body_pos, wp.vec3), f32(ch.body_ipos, wp.vec3)
    m.body_mass, m.body_inertia = f32(ch.body_mass), f32(ch.body_inertia, wp.vec3)
    m.jnt_type, m.jnt_qposadr, m.jnt_dofadr = i32(ch.jnt_type), i32(ch.jnt_qposadr), i32(ch.jnt_dofadr)
    m.jnt_pos, m.jnt_axis = f32(ch.jnt_pos, wp.vec3), f32(ch.jnt_axis, wp.vec3)
    m.jnt_stiffness = f32(ch.jnt_stiffness)
    m.dof_body, m.dof_jnt = i32(ch.dof_body), i32(ch.dof_jnt)
    m.dof_armature, m.dof_damping = f32(ch.dof_armature), f32(ch.dof_damping)
    m.dof_madr, m.dof_mnnz, m.m_col = i32(madr), i32(mnnz), i32(col)
    m.qpos0, m.qpos_spring = f32(ch.qpos0), f32(ch.qpos_spring)
    m.nsp = len(ch.support_point_names)
    m.sp_body = i32(ch.support_body if m.nsp else [0])
    m.sp_pos = f32(ch.support_pos if m.nsp else np.zeros((1, 1, 3)), wp.vec3)
    m.sp_radius = f32(ch.support_radius if m.nsp else np.zeros((1, 1)))
    m.body_scale = f32(ch.body_scale)
    return m


@wp.kernel
def _gather_vec3(src: wp.array2d(dtype=wp.vec3), idx: wp.array(dtype=int), out: wp.array2d(dtype=wp.vec3)):
    i, k = wp.tid()
    out[i, k] = src[idx[i] % src.shape[0], k]


@wp.kernel
def _gather_float(src: wp.array2d(dtype=float), idx: wp.array(dtype=int), out: wp.array2d(dtype=float)):
    i, k = wp.tid()
    out[i, k] = src[idx[i] % src.shape[0], k]


# the Model's arrays with one row per variant (their first axis), the rest shared by all variants
PER_VARIANT = ("body_pos", "body_ipos", "body_inertia", "jnt_pos", "sp_pos", "body_mass", "jnt_stiffness",
               "dof_armature", "dof_damping", "sp_radius", "body_scale")


def gather_model(m: Model, idx: wp.array, device) -> Model:
    """The Model whose variant k is variant idx[k] of m (idx [n] int32 on ``device``), gathered
    on the device: what make_model makes of Character.variant(idx), without the host's copies
    and upload. The arrays shared by all variants are m's."""
    g = Model()
    for name in Model.vars:
        setattr(g, name, getattr(m, name))
    n = idx.shape[0]
    for name in PER_VARIANT:
        src = getattr(m, name)
        flat = src.reshape((src.shape[0], 1)) if src.ndim == 1 else src
        out = wp.empty((n, flat.shape[1]), dtype=flat.dtype, device=device)
        wp.launch(_gather_vec3 if flat.dtype == wp.vec3 else _gather_float, dim=out.shape, device=device,
                  inputs=[flat, idx, out])
        setattr(g, name, out.reshape((n,)) if src.ndim == 1 else out)
    g.nvariant = n
    return g


def make_data(m: Model, n: int, device, zeroed: bool = True) -> Data:
    """Scratch for a batch of n instances, indexed [element, instance]; zeroed False leaves it
    uninitialised, for kernels that write each value before they read it (those of
    warpanim/dynamics.py; tests/test_dynamics.py runs them on scratch filled with NaN).

    On CUDA the memory is element-major (a warp's threads read consecutive addresses); on the
    CPU, where one thread walks the instances in turn, it is instance-major (each instance's
    scratch is contiguous and stays in cache): a transposed view, so the kernels are the same.
    """
    nb, nv, nnz = m.nbody, m.nv, m.m_col.shape[0]
    cuda = wp.get_device(device).is_cuda
    alloc = wp.zeros if zeroed else wp.empty

    def z(rows, dt):
        rows = max(rows, 1)
        if cuda:
            return alloc((rows, n), dtype=dt, device=device)
        return alloc((n, rows), dtype=dt, device=device).transpose()

    d = Data()
    d.xpos, d.xquat, d.xipos, d.xorigin = z(nb, wp.vec3), z(nb, wp.quat), z(nb, wp.vec3), z(nb, wp.vec3)
    d.cinert_I, d.cinert_h, d.cinert_m = z(nb, wp.mat33), z(nb, wp.vec3), z(nb, float)
    d.crb_I, d.crb_h, d.crb_m = z(nb, wp.mat33), z(nb, wp.vec3), z(nb, float)
    d.cdof, d.cdof_dot = z(nv, wp.spatial_vector), z(nv, wp.spatial_vector)
    d.cvel, d.cacc, d.cfrc = z(nb, wp.spatial_vector), z(nb, wp.spatial_vector), z(nb, wp.spatial_vector)
    d.M, d.vec, d.jac = z(nnz, float), z(nv, float), z(nv, float)
    return d
