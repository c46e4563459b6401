"""Batched inverse kinematics: poses per second and accuracy, against a MuJoCo-based solver.

    python benchmarks/ik.py [--device cuda:0] [--sizes 1,64,1024,16384]

Targets: both hands (position) and both feet (position and orientation) of random poses of the
built-in humanoid within 60 % of every joint range, solved from the rest pose by ``wa.ik.solve``
(damped least squares on the device, joint limits, restarts). The peer, same run: the same
damped least squares on one CPU thread with MuJoCo's Jacobians (mj_kinematics, mj_jac), the
same damping, step limit and tolerance, clamped to the joint ranges, per pose. Reported:
microseconds per pose, the share of poses within 1 mm and 0.01 rad. Appends to
benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import mujoco
import numpy as np
import warp as wp

import warpanim as wa
from warpanim._warp import resolve_device

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402

BODIES = ("hand_r", "hand_l", "foot_l", "foot_r")


def problem(ch, n, seed=0):
    rng = np.random.default_rng(seed)
    q = np.tile(ch.rest_pose()[0], (n, 1))
    lo, hi = ch.dof_range[6:, 0], ch.dof_range[6:, 1]
    q[:, 7:] = rng.uniform(0.6 * lo, 0.6 * hi, (n, ch.nv - 6))
    x = wa.dynamics.forward_kinematics(ch, q).astype(float)
    k = [ch.body_names.index(b) for b in BODIES]
    return [wa.ik.Target(b, x[:, j, :3], orientation=x[:, j, 3:] if b.startswith("foot") else None)
            for b, j in zip(BODIES, k)]


def mujoco_dls(ch, targets, i, iterations=200, damping=0.02, max_step=0.2, tol=1e-4):
    """One pose with MuJoCo's Jacobians: the same iteration as kernels/ik.py, without restarts."""
    m = ch.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = ch.rest_pose()[0]
    lo, hi = ch.dof_range[:, 0], ch.dof_range[:, 1]
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for _ in range(iterations):
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        rows, errs = [], []
        for t in targets:
            b = ch.body_names.index(t.body) + 1
            mujoco.mj_jacBody(m, d, jp, jr, b)
            rows.append(jp[:, 6:].copy())
            errs.append(t.position[i] - d.xpos[b])
            if t.orientation is not None:
                dq = np.zeros(3)
                neg = np.zeros(4)
                mujoco.mju_negQuat(neg, d.xquat[b])
                r = np.zeros(4)
                mujoco.mju_mulQuat(r, t.orientation[i], neg)
                mujoco.mju_quat2Vel(dq, r, 1.0)
                rows.append(jr[:, 6:].copy())
                errs.append(dq)
        e = np.concatenate(errs)
        if all(np.linalg.norm(x) < tol for x in errs):
            break
        J = np.vstack(rows)
        step = J.T @ np.linalg.solve(J @ J.T + damping ** 2 * np.eye(len(e)), e)
        step *= min(1.0, max_step / max(np.abs(step).max(), 1e-12))
        d.qpos[7:] = np.clip(d.qpos[7:] + step, lo[6:], hi[6:])
    mujoco.mj_kinematics(m, d)
    return max(np.linalg.norm(t.position[i] - d.xpos[ch.body_names.index(t.body) + 1]) for t in targets)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--sizes", default=None)
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    cuda = wp.get_device(dev).is_cuda
    sizes = [int(s) for s in (args.sizes or ("1,64,1024,16384,65536" if cuda else "1,64,1024")).split(",")]
    ch = wa.load_character("humanoid")
    wa.ik.solve(ch, problem(ch, 2), device=dev)  # compile
    lines = ["| N | warpanim us / pose | within 1 mm and 0.01 rad | MuJoCo CPU DLS us / pose (1 thread) | "
             "MuJoCo DLS within 1 mm |", "|---|---|---|---|---|"]
    tg = problem(ch, 32, seed=1)
    t0 = time.perf_counter()
    errs = [mujoco_dls(ch, tg, i) for i in range(32)]
    peer_t, peer_ok = (time.perf_counter() - t0) / 32, np.mean(np.array(errs) < 1e-3)
    for n in sizes:
        tg = problem(ch, n)
        wa.ik.solve(ch, tg, device=dev)
        wp.synchronize_device(dev)
        t0 = time.perf_counter()
        res = wa.ik.solve(ch, tg, device=dev)
        wp.synchronize_device(dev)
        t = (time.perf_counter() - t0) / n
        ok = np.mean((res.position_error.max(1) < 1e-3) & (res.orientation_error.max(1) < 1e-2))
        lines.append(f"| {n:,} | {t * 1e6:,.1f} | {ok:.1%} | {peer_t * 1e6:,.0f} | {peer_ok:.0%} |")
        print(lines[-1], flush=True)
    name = wp.get_device(dev).name if cuda else "CPU (1 thread)"
    report("ik", name, "ik.py", argv, "Both hands (position) and both feet (position, orientation) of random "
           "poses, from the rest pose; warpanim's time includes the restarts of instances that miss; the "
           "peer is the same iteration per pose with MuJoCo's Jacobians (no restarts), on 32 poses.", lines,
           not args.no_results)


if __name__ == "__main__":
    main()
