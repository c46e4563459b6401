"""MuJoCo references (float64) and model/state generators for the tests.

References come from MuJoCo itself (mj_inverse, mj_fullM, mj_forward, mj_kinematics) with
constraints disabled, never from warpanim. ``PenaltyContact`` is warpanim's documented contact
model written again on MuJoCo's kinematics (mj_jac, mj_applyFT), for the contact tests and for
benchmarks/walk_plan.py's playback in MuJoCo.
"""

from __future__ import annotations

import mujoco
import numpy as np


def reference_model(ch) -> mujoco.MjModel:
    """The character's compiled MuJoCo model with constraints (contacts, limits) disabled."""
    m = ch.mj_model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return m


def random_states(ch, n, rng, spread=0.6, speed=2.0):
    """n random (q, qd, qdd) in MuJoCo's layout: unit root quaternions, joints about qpos0."""
    m = ch.mj_model
    q = np.tile(m.qpos0, (n, 1))
    qd = rng.normal(scale=speed, size=(n, m.nv))
    qdd = rng.normal(scale=5.0, size=(n, m.nv))
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            q[:, a:a + 3] = rng.uniform(-1, 1, (n, 3))
            quat = rng.normal(size=(n, 4))
            q[:, a + 3:a + 7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        else:
            q[:, a] += rng.uniform(-spread, spread, n)
    return q, qd, qdd


def mj_eval(m, q, qd=None, qdd=None, xfrc=None, tau=None):
    """MuJoCo per instance, stacked: M, xpos, xquat (world excluded), com and com_vel (of all bodies), qacc for
    the applied forces tau (zero if None), and qfrc_inverse where qdd is given."""
    d = mujoco.MjData(m)
    out = {k: [] for k in ("M", "xpos", "xquat", "com", "com_vel", "qacc", "qfrc_inverse")}
    for i in range(len(q)):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q[i]
        d.qvel[:] = 0 if qd is None else qd[i]
        d.xfrc_applied[1:] = 0 if xfrc is None else xfrc[i]
        d.qfrc_applied[:] = 0 if tau is None else tau[i]
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        out["M"].append(M)
        out["xpos"].append(d.xpos[1:].copy())
        out["xquat"].append(d.xquat[1:].copy())
        out["com"].append(d.subtree_com[0].copy())
        mujoco.mj_subtreeVel(m, d)
        out["com_vel"].append(d.subtree_linvel[0].copy())
        out["qacc"].append(d.qacc.copy())
        if qdd is not None:
            d.qacc[:] = qdd[i]
            mujoco.mj_inverse(m, d)
            out["qfrc_inverse"].append(d.qfrc_inverse.copy())
    return {k: np.array(v) for k, v in out.items() if v}


def rel_err(a, ref):
    """Norm-wise relative error per instance: max |a - ref| / max |ref| over each instance's entries."""
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    axes = tuple(range(1, ref.ndim))
    return np.abs(a - ref).max(axis=axes) / np.maximum(np.abs(ref).max(axis=axes), 1e-12)


def _v(x):
    return " ".join(f"{c:.6g}" for c in x)


def random_tree_mjcf(rng, nbody=8, free_root=True, two_trees=False) -> str:
    """MJCF for a random tree: hinge and slide joints (0-3 per body, so some bodies are welded),
    offset and rotated frames and inertias, armature, damping, springs with springref, joint
    ref; a free or fixed root; optionally a second, fixed-base tree."""

    def quat():
        u = rng.normal(size=4)
        return _v(u / np.linalg.norm(u))

    def unit():
        u = rng.normal(size=3)
        return _v(u / np.linalg.norm(u))

    def body(name, indent, free):
        a, b = rng.uniform(0.02, 0.1, 2)
        diag = [a, b, rng.uniform(abs(a - b) + 0.005, a + b)]  # triangle inequality
        out = [f'<body name="{name}" pos="{_v(rng.uniform(-0.3, 0.3, 3))}" quat="{quat()}">',
               f'  <inertial pos="{_v(rng.uniform(-0.1, 0.1, 3))}" quat="{quat()}" '
               f'mass="{rng.uniform(0.5, 4.0):.4g}" diaginertia="{_v(diag)}"/>']
        if free:
            out.append(f'  <freejoint name="{name}_free"/>')
        else:
            for k in range(rng.integers(0, 4)):
                kind = "slide" if rng.random() < 0.25 else "hinge"
                out.append(f'  <joint name="{name}_j{k}" type="{kind}" pos="{_v(rng.uniform(-0.1, 0.1, 3))}" '
                           f'axis="{unit()}" armature="{rng.uniform(0, 0.05):.3g}" '
                           f'damping="{rng.uniform(0, 0.5):.3g}" stiffness="{rng.uniform(0, 2):.3g}" '
                           f'springref="{rng.uniform(-0.5, 0.5):.3g}" ref="{rng.uniform(-0.3, 0.3):.3g}"/>')
        out.append('  <geom type="sphere" size="0.05" contype="0" conaffinity="0"/>')
        return [indent + line for line in out]

    lines, chain = [], []  # chain: the open bodies from the root down
    for i in range(nbody):
        if chain:  # the parent is a random body on the open chain
            while len(chain) > rng.integers(1, len(chain) + 1):
                chain.pop()
                lines.append("  " * (len(chain) + 2) + "</body>")
        lines += body(f"b{i}", "  " * (len(chain) + 2), free_root and i == 0)
        chain.append(i)
    while chain:
        chain.pop()
        lines.append("  " * (len(chain) + 2) + "</body>")
    if two_trees:
        lines += body("fixed", "    ", False)[:-1]
        lines += ['      <joint name="fixed_hinge" axis="0 1 0" damping="0.2"/>',
                  '      <geom type="sphere" size="0.05" contype="0" conaffinity="0"/>', "    </body>"]
    return ('<mujoco>\n  <option gravity="0.3 -0.2 -9.81"/>\n  <worldbody>\n' + "\n".join(lines)
            + "\n  </worldbody>\n</mujoco>\n")


class PenaltyContact:
    """warpanim's contact model (kernels/contact.py) written again on MuJoCo's kinematics, for the
    corners of the box geoms of the bodies whose names start with ``prefix``, their own MuJoCo
    contacts switched off: per corner below z = 0 a normal spring and damper (N/m, N s/m), a
    stiction spring and damper to an anchor set where the corner touches down, Coulomb's limit
    (the anchor dragged along while sliding). ``params`` has ContactParams' attributes.
    ``apply`` puts the forces of the state in d (after mj_forward) into d.qfrc_applied, and
    their normal damping in generalized coordinates, sum c J_z^T J_z over the corners whose
    normal force is not clamped at 0, into ``damping`` [nv, nv], which the step makes implicit."""

    def __init__(self, m, params, prefix):
        self.k, self.c, self.mu = params.stiffness, params.damping, params.friction
        self.kt, self.ct = params.tangent_stiffness, params.tangent_damping
        self.geoms = [g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith(prefix)]
        m.geom_contype[self.geoms] = m.geom_conaffinity[self.geoms] = 0
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        self.local = {g: signs * m.geom_size[g] for g in self.geoms}
        self.anchor, self.jac = {}, np.zeros((3, m.nv))

    def apply(self, m, d):
        d.qfrc_applied[:] = 0.0
        self.damping = np.zeros((m.nv, m.nv))
        for g in self.geoms:
            b = m.geom_bodyid[g]
            for k, p in enumerate(d.geom_xpos[g] + self.local[g] @ d.geom_xmat[g].reshape(3, 3).T):
                if p[2] >= 0.0:
                    self.anchor.pop((g, k), None)
                    continue
                mujoco.mj_jac(m, d, self.jac, None, p, b)
                v = self.jac @ d.qvel
                fn = -self.k * p[2] - self.c * v[2]
                if fn > 0.0:
                    self.damping += self.c * np.outer(self.jac[2], self.jac[2])
                fn = max(fn, 0.0)
                a = self.anchor.setdefault((g, k), p.copy())
                ft = -self.kt * (p - a) - self.ct * v
                ft[2] = 0.0
                f = np.linalg.norm(ft)
                if f > self.mu * fn:
                    ft *= self.mu * fn / f
                    self.anchor[g, k] = p + ft / self.kt
                mujoco.mj_applyFT(m, d, ft + [0.0, 0.0, fn], np.zeros(3), p, b, d.qfrc_applied)
