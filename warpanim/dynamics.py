"""Batched rigid-body dynamics of a character: numpy in, numpy out, leading axis = instance.

No contacts and no joint limits; gravity, joint armature, damping and springs (about
springref) as MuJoCo computes them, in MuJoCo's qpos / qvel layout, so every result can be
compared with MuJoCo's for the same MJCF (``ch.mj_model``). Inputs are converted to float32,
the device precision. ``device=None`` means CUDA where Warp finds a GPU, else the CPU. The
functions may be called from several threads at once (walk.py plans gaits so): on the CPU they
run at once, on CUDA they take turns.

External forces ``xfrc`` [N, nbody, 6] are MuJoCo's ``xfrc_applied`` for the character's
bodies (world excluded): a force (N) and a torque (N m), world coordinates, at each body's
centre of mass.
"""

from __future__ import annotations

import functools
import inspect
import threading

import numpy as np
import warp as wp

from ._warp import resolve_device
from .character import Character
from .rotations import qrot
from .kernels import dynamics as K


_CUDA = threading.RLock()


def in_turn_on_cuda(fn):
    """fn, called from several threads at once, takes turns on CUDA devices (its Warp arrays made,
    used and freed within its turn): Warp's CUDA state is not safe for use by threads at once
    (NVIDIA/warp#1491; walk plans made in threads left the simulation's graph capture an
    "unknown stream"). On the CPU the calls run at once."""
    sig = inspect.signature(fn)

    @functools.wraps(fn)
    def call(*args, **kwargs):
        if resolve_device(sig.bind(*args, **kwargs).arguments.get("device")).startswith("cuda"):
            with _CUDA:
                return fn(*args, **kwargs)
        return fn(*args, **kwargs)
    return call


def _batch(name: str, a, width, n=None) -> np.ndarray:
    """a as a C-contiguous float32 array of shape [N, *width]; a clear error otherwise."""
    a = np.asarray(a)
    width = (width,) if isinstance(width, int) else tuple(width)
    if a.ndim != 1 + len(width) or a.shape[1:] != width or (n is not None and a.shape[0] != n):
        want = f"[{'N' if n is None else n}, {', '.join(map(str, width))}]"
        hint = " (one instance: add a leading axis, e.g. q[None])" if a.shape == width else ""
        raise ValueError(f"{name} must have shape {want}, got {list(a.shape)}{hint}")
    if not np.issubdtype(a.dtype, np.number):
        raise ValueError(f"{name} must be numeric, got dtype {a.dtype}")
    return np.ascontiguousarray(a, np.float32)


class _Batch:
    """One call: the device, the model on it, scratch for N instances and the uploaded inputs."""

    def __init__(self, ch: Character, q, device):
        if not isinstance(ch, Character):
            raise TypeError(f"expected a Character (warpanim.load_character), got {type(ch).__name__}")
        self.ch, self.dev = ch, resolve_device(device)
        q = _batch("q", q, ch.nq)
        self.n = q.shape[0]
        self.m = ch.device_model(self.dev)
        # uninitialised: every kernel here writes each scratch value before it reads it
        # (tests/test_dynamics.py runs them on scratch filled with NaN)
        self.d = K.make_data(self.m, self.n, self.dev, zeroed=False)
        self.q = wp.array(q, dtype=float, device=self.dev)

    def vec(self, name, a):
        return wp.array(_batch(name, a, self.ch.nv, self.n), dtype=float, device=self.dev)

    def xfrc(self, xfrc):
        if xfrc is None:
            return [wp.zeros((1, 1, 1), dtype=float, device=self.dev), 0]
        return [wp.array(_batch("xfrc", xfrc, (self.ch.nbody, 6), self.n), dtype=float, device=self.dev), 1]

    def out(self, *shape):
        return wp.zeros((self.n, *shape), dtype=float, device=self.dev)

    def launch(self, kernel, *args):
        wp.launch(kernel, dim=self.n, inputs=[self.m, self.d, self.q, *args], device=self.dev)


@in_turn_on_cuda
def inverse_dynamics(ch: Character, q, qd, qdd, xfrc=None, device=None) -> np.ndarray:
    """Generalized forces tau [N, nv] that give accelerations qdd: M qdd + c - passive - J^T xfrc.

    Equals MuJoCo's ``qfrc_inverse`` (constraints disabled) minus J^T xfrc_applied.
    """
    b = _Batch(ch, q, device)
    tau = b.out(ch.nv)
    b.launch(K.inverse_dynamics_kernel, b.vec("qd", qd), b.vec("qdd", qdd), *b.xfrc(xfrc), tau)
    return tau.numpy()


def _free_joint(ch: Character):
    """Index of the character's first free joint, or None."""
    return next((j for j, t in enumerate(ch.jnt_type) if t == 0), None)


def zmp(ch: Character, q, qd, qdd, ground_z: float = 0.0, device=None) -> np.ndarray:
    """Zero-moment point [N, 2] (m, world xy) of the motion q, qd, qdd of a free-root character
    on the plane z = ``ground_z``: the point about which the ground reaction that the motion
    needs (the free root's rows of inverse dynamics, nothing else acting) has no horizontal
    moment. At rest it is the centre of mass' projection. A motion can be carried by the ground
    only where this point lies in the support polygon (Vukobratovic); a walker's plan that keeps
    it there for a point-mass model may not for the full body, whose legs swing (docs/motions-log.md).
    """
    free = _free_joint(ch)
    if free is None:
        raise ValueError(f"character '{ch.name}' has no free root: the ground carries nothing")
    tau = inverse_dynamics(ch, q, qd, qdd, device=device).astype(float)
    a, qa = ch.jnt_dofadr[free], ch.jnt_qposadr[free]
    q = np.asarray(q, float).reshape(-1, ch.nq)
    F, T = tau[:, a:a + 3], qrot(q[:, qa + 3:qa + 7], tau[:, a + 3:a + 6])  # at the root, world axes
    r = q[:, qa:qa + 3] - np.array([0.0, 0.0, ground_z])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.stack([r[:, 0] - (T[:, 1] + r[:, 2] * F[:, 0]) / F[:, 2],
                         r[:, 1] + (T[:, 0] - r[:, 2] * F[:, 1]) / F[:, 2]], 1)


@in_turn_on_cuda
def mass_matrix(ch: Character, q, device=None) -> np.ndarray:
    """Joint-space inertia M [N, nv, nv] including armature (MuJoCo's mj_fullM)."""
    b = _Batch(ch, q, device)
    M = b.out(ch.nv, ch.nv)
    b.launch(K.mass_matrix_kernel, M)
    return M.numpy()


@in_turn_on_cuda
def forward_dynamics(ch: Character, q, qd, tau, xfrc=None, device=None) -> np.ndarray:
    """Accelerations qdd [N, nv] = M^-1 (tau - c + passive + J^T xfrc) (MuJoCo's qacc, no constraints)."""
    b = _Batch(ch, q, device)
    qdd = b.out(ch.nv)
    b.launch(K.forward_dynamics_kernel, b.vec("qd", qd), b.vec("tau", tau), *b.xfrc(xfrc), qdd)
    return qdd.numpy()


@in_turn_on_cuda
def hybrid_dynamics(ch: Character, q, qd, qdd, xfrc=None, device=None) -> tuple[np.ndarray, np.ndarray]:
    """Free roots unactuated, joint accelerations given.

    qdd [N, nv] gives the accelerations of every DOF except the free roots' (those rows are
    ignored). Returns (qdd, tau): qdd with the root rows solved so that the roots need no
    force, and the joint forces tau [N, nv] with zero root rows. For a fixed-base character
    this is inverse dynamics.
    """
    b = _Batch(ch, q, device)
    qdd_full, tau = b.vec("qdd", qdd), b.out(ch.nv)
    b.launch(K.hybrid_dynamics_kernel, b.vec("qd", qd), qdd_full, *b.xfrc(xfrc), tau)
    return qdd_full.numpy(), tau.numpy()


@in_turn_on_cuda
def forward_kinematics(ch: Character, q, device=None) -> np.ndarray:
    """World pose [N, nbody, 7] of each body (world excluded, MuJoCo's order): xyz (m), quaternion wxyz."""
    b = _Batch(ch, q, device)
    x = b.out(ch.nbody, 7)
    b.launch(K.forward_kinematics_kernel, x)
    return x.numpy()


@in_turn_on_cuda
def centre_of_mass(ch: Character, q, device=None) -> np.ndarray:
    """The centre of mass [N, 3] (m, world) of all bodies of each instance at q [N, nq]."""
    b = _Batch(ch, q, device)
    c = b.out(3)
    b.launch(K.centre_of_mass_kernel, c)
    return c.numpy()


@in_turn_on_cuda
def centre_of_mass_velocity(ch: Character, q, qd, device=None) -> np.ndarray:
    """The velocity [N, 3] (m/s, world) of the centre of mass of all bodies of each instance at
    q [N, nq] moving at qd [N, nv] (MuJoCo's subtree_linvel of the world body)."""
    b = _Batch(ch, q, device)
    v = b.out(3)
    b.launch(K.centre_of_mass_velocity_kernel, b.vec("qd", qd), v)
    return v.numpy()


@in_turn_on_cuda
def body_motion(ch: Character, q, qd, device=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """In one launch: the world pose [N, nbody, 7] of each body (as forward_kinematics), the
    centre of mass [N, 3] (m, world; as centre_of_mass) and its velocity [N, 3] (m/s; as
    centre_of_mass_velocity), for a feedback movement that needs all three at every tick."""
    if not isinstance(ch, Character):
        raise TypeError(f"expected a Character (warpanim.load_character), got {type(ch).__name__}")
    q = _batch("q", q, ch.nq)
    state = np.concatenate([q, _batch("qd", qd, ch.nv, len(q))], 1)
    dev = resolve_device(device)
    x, c = body_motion_on_device(ch, wp.array(state, dtype=float, device=dev), dev)
    c = c.numpy()
    return x.numpy(), c[:, :3], c[:, 3:]


@in_turn_on_cuda
def body_motion_on_device(ch: Character, state: wp.array, device=None) -> tuple[wp.array, wp.array]:
    """body_motion on the device, for a feedback kernel: from state [N, >= nq + nv] (a Warp
    array of float32 on ``device``: q's columns, then qd's), the world pose of each body
    [N, nbody, 7] and the centre of mass and its velocity [N, 6] (m, m/s), as Warp arrays there."""
    dev = resolve_device(device)
    if state.ndim != 2 or state.shape[1] < ch.nq + ch.nv or state.dtype != wp.float32:
        raise ValueError(f"state must be a float32 Warp array [N, >= {ch.nq + ch.nv}] (q, then qd), got "
                         f"{state.dtype.__name__} {list(state.shape)}")
    n, m = state.shape[0], ch.device_model(dev)
    d = K.make_data(m, n, dev, zeroed=False)
    x, c = wp.empty((n, ch.nbody, 7), dtype=float, device=dev), wp.empty((n, 6), dtype=float, device=dev)
    wp.launch(K.body_motion_kernel, dim=n, device=dev,
              inputs=[m, d, state[:, :ch.nq], state[:, ch.nq:ch.nq + ch.nv], x, c])
    return x, c


def set_down(ch: Character, q, depth: float = 0.0, ground_z: float = 0.0, device=None) -> np.ndarray:
    """q [N, nq] with each instance moved vertically (its free root's z) so that its lowest
    support point is ``depth`` m below the plane z = ``ground_z``: a pose set down on the ground
    (standing, a few tenths of a mm deep: 5e-4 for the humanoid), not floating, not inside it."""
    _batch("q", q, ch.nq)
    q = np.array(q, float).reshape(-1, ch.nq)
    free = _free_joint(ch)
    if free is None or not len(ch.support_point_names):
        raise ValueError(f"character '{ch.name}' needs a free root and support points to be set down")
    var = np.arange(len(q)) % ch.num_variants
    x = forward_kinematics(ch, q, device).astype(float)
    b = ch.support_body - 1
    p = x[:, b, :3] + qrot(x[:, b, 3:], ch.support_pos[var])
    low = (p[..., 2] - ch.support_radius[var]).min(1)
    q[:, ch.jnt_qposadr[free] + 2] -= low - ground_z + depth
    return q
