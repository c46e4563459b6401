"""Throughput of wa.dynamics: inverse dynamics, mass matrix and forward dynamics per instance.

    python benchmarks/dynamics.py [--device cpu|cuda:0] [--sizes 1,16,256,4096,65536] [--model humanoid]

For each batch size N: ns per instance for each of the three kernels (states already on the
device, no transfers; on CUDA the three launches are one captured graph, replayed), beside
the peers measured in the same run on the same model and states: MuJoCo on the CPU (one
thread, mj_inverse + mj_forward per state, constraints and contacts off) and, on CUDA where
installed, MuJoCo Warp (its inverse + forward over N worlds, one captured graph, contacts and
constraints off). Prints a table and appends it to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import pathlib
import platform
import sys

import mujoco
import numpy as np
import warp as wp

import warpanim as wa
from warpanim._warp import resolve_device
from warpanim.kernels import dynamics as K

sys.path[:0] = [str(pathlib.Path(__file__).parent), str(pathlib.Path(__file__).parents[1] / "tests")]
from mjref import random_states  # noqa: E402  (the tests' states: the same generator)
from report import report, timeit  # noqa: E402


# The factorisation choice, measured: kinematics + CRBA, then M x = 1 solved either with
# warpanim's tree-sparse L^T D L (no fill-in) or with a dense Cholesky of the full M.
@wp.kernel
def sparse_solve_kernel(m: K.Model, d: K.Data, q: wp.array2d(dtype=float), out: wp.array(dtype=float)):
    i = wp.tid()
    K.kinematics(m, d, i, q)
    K.composite_inertia(m, d, i)
    K.mass_matrix(m, d, i)
    for k in range(m.nv):
        d.vec[k, i] = 1.0
    K.factor(m, d, i)
    K.solve(m, d, i)
    out[i] = d.vec[0, i]


@wp.kernel
def dense_solve_kernel(m: K.Model, d: K.Data, q: wp.array2d(dtype=float), A: wp.array3d(dtype=float),
                       out: wp.array(dtype=float)):
    i = wp.tid()
    K.kinematics(m, d, i, q)
    K.composite_inertia(m, d, i)
    K.mass_matrix(m, d, i)
    n = m.nv
    for k in range(n):  # expand the sparse rows into the dense lower triangle
        for j in range(k + 1):
            A[k, j, i] = 0.0
        adr = m.dof_madr[k]
        for p in range(m.dof_mnnz[k]):
            A[k, m.m_col[adr + p], i] = d.M[adr + p, i]
    for j in range(n):  # Cholesky, lower triangle in place
        s = A[j, j, i]
        for k in range(j):
            s -= A[j, k, i] * A[j, k, i]
        A[j, j, i] = wp.sqrt(s)
        for r in range(j + 1, n):
            t = A[r, j, i]
            for k in range(j):
                t -= A[r, k, i] * A[j, k, i]
            A[r, j, i] = t / A[j, j, i]
    for r in range(n):  # L y = 1, then L^T x = y
        t = float(1.0)
        for k in range(r):
            t -= A[r, k, i] * d.vec[k, i]
        d.vec[r, i] = t / A[r, r, i]
    for rr in range(n):
        r = n - 1 - rr
        t = d.vec[r, i]
        for k in range(r + 1, n):
            t -= A[k, r, i] * d.vec[k, i]
        d.vec[r, i] = t / A[r, r, i]
    out[i] = d.vec[0, i]


def bench_warpanim(ch, q, qd, qdd, tau, dev):
    n = len(q)
    m = ch.device_model(dev)
    d = K.make_data(m, n, dev)
    arr = lambda a: wp.array(a.astype(np.float32), dtype=float, device=dev)  # noqa: E731
    q_, qd_, qdd_, tau_ = arr(q), arr(qd), arr(qdd), arr(tau)
    out = wp.zeros((n, ch.nv), dtype=float, device=dev)
    dense = wp.zeros((n, ch.nv, ch.nv), dtype=float, device=dev)
    nox = wp.zeros((1, 1, 1), dtype=float, device=dev)
    launches = {
        "inverse": (K.inverse_dynamics_kernel, [m, d, q_, qd_, qdd_, nox, 0, out]),
        "mass": (K.mass_matrix_kernel, [m, d, q_, dense]),
        "forward": (K.forward_dynamics_kernel, [m, d, q_, qd_, tau_, nox, 0, out]),
    }
    cuda = wp.get_device(dev).is_cuda
    A = (wp.zeros((ch.nv, ch.nv, n), dtype=float, device=dev) if cuda
         else wp.zeros((n, ch.nv, ch.nv), dtype=float, device=dev).transpose((1, 2, 0)))
    x = wp.zeros(n, dtype=float, device=dev)
    launches["sparse_solve"] = (sparse_solve_kernel, [m, d, q_, x])
    launches["dense_solve"] = (dense_solve_kernel, [m, d, q_, A, x])
    sync = lambda: wp.synchronize_device(dev)  # noqa: E731
    res = {}
    for name, (kernel, args) in launches.items():
        fn = lambda k=kernel, a=args: wp.launch(k, dim=n, inputs=a, device=dev)  # noqa: E731
        if cuda:
            fn()
            with wp.ScopedCapture(device=dev) as cap:
                fn()
            fn = lambda g=cap.graph: wp.capture_launch(g)  # noqa: E731
        res[name] = timeit(fn, sync) / n
    return res


def bench_mujoco_cpu(ch, q, qd, qdd, tau, max_states=512):
    m = ch.mj_model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_CONTACT)
    d = mujoco.MjData(m)
    k = min(len(q), max_states)  # per-state cost does not depend on N on one thread

    def inverse():
        for i in range(k):
            d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(m, d)

    def forward():
        for i in range(k):
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q[i], qd[i], tau[i]
            mujoco.mj_forward(m, d)

    return {"inverse": timeit(inverse, lambda: None) / k, "forward": timeit(forward, lambda: None) / k}


def bench_mujoco_warp(ch, q, qd, qdd, tau, dev):
    try:
        import mujoco_warp as mjw
    except ImportError:
        return None
    n = len(q)
    mjm = ch.mj_model
    mjm.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_CONTACT)
    with wp.ScopedDevice(dev):
        m = mjw.put_model(mjm)
        d = mjw.make_data(mjm, nworld=n, nconmax=1, njmax=1)  # contacts and constraints are off
        for name, a in (("qpos", q), ("qvel", qd), ("qacc", qdd), ("qfrc_applied", tau)):
            getattr(d, name).assign(a.astype(np.float32))
        res = {}
        for name, fn in (("inverse", mjw.inverse), ("forward", mjw.forward)):
            fn(m, d)
            with wp.ScopedCapture() as cap:
                fn(m, d)
            res[name] = timeit(lambda g=cap.graph: wp.capture_launch(g), wp.synchronize) / n
    return res


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--sizes", default=None, help="comma-separated batch sizes")
    p.add_argument("--model", default="humanoid", help="built-in character or MJCF path")
    p.add_argument("--no-results", action="store_true", help="do not append to RESULTS.md")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    cuda = wp.get_device(dev).is_cuda
    sizes = [int(s) for s in (args.sizes or ("1,16,256,4096,16384,65536" if cuda else "1,16,256,4096")).split(",")]
    ch = wa.load_character(args.model)
    dev_name = wp.get_device(dev).name if cuda else f"CPU ({platform.processor() or platform.machine()}, 1 thread)"
    q, qd, qdd = random_states(ch, max(sizes), np.random.default_rng(0))
    tau = np.random.default_rng(1).normal(scale=5, size=qd.shape)
    mj = bench_mujoco_cpu(ch, q, qd, qdd, tau)
    rows = []
    for n in sizes:
        w = bench_warpanim(ch, q[:n], qd[:n], qdd[:n], tau[:n], dev)
        mw = bench_mujoco_warp(ch, q[:n], qd[:n], qdd[:n], tau[:n], dev) if cuda else None
        rows.append((n, w, mw))
        print(f"N={n}: warpanim {w}, MuJoCo Warp {mw}, MuJoCo CPU {mj} (s per instance)", flush=True)
    ns = lambda s: f"{s * 1e9:,.0f}"  # noqa: E731
    peer = lambda mw, k: ns(mw[k]) if mw else ("not installed" if cuda else "n/a (CPU run)")  # noqa: E731
    lines = ["| N | warpanim inverse | warpanim mass matrix | warpanim forward | MuJoCo CPU inverse "
             "| MuJoCo CPU forward | MuJoCo Warp inverse | MuJoCo Warp forward "
             "| CRBA + tree-sparse LTDL solve | CRBA + dense Cholesky solve |", "|" + "---|" * 10]
    for n, w, mw in rows:
        lines.append(f"| {n} | {ns(w['inverse'])} | {ns(w['mass'])} | {ns(w['forward'])} | {ns(mj['inverse'])} "
                     f"| {ns(mj['forward'])} | {peer(mw, 'inverse')} | {peer(mw, 'forward')} "
                     f"| {ns(w['sparse_solve'])} | {ns(w['dense_solve'])} |")
    report("dynamics", dev_name, "dynamics.py", argv,
           f"Model {ch.name} (nq {ch.nq}, nv {ch.nv}, {ch.nbody} bodies). Nanoseconds per instance (lower is "
           "better); MuJoCo CPU is one thread, per state; each forward (warpanim's and the peers') includes the "
           "mass matrix and its factorisation.", lines, not args.no_results)


if __name__ == "__main__":
    main()
