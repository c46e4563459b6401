"""``warpanim check``: a batch of passive humanoids tumbling in free fall, checked against physics.

It runs the engine's core on the device: batched forward dynamics and semi-implicit
integration of the built-in humanoid. MuJoCo is the judge of what physics requires of free
fall: the centre of mass follows the ballistic path, and the angular momentum about it is
conserved (gravity exerts no torque about the CoM; joint damping is internal).
"""

from __future__ import annotations

import sys
import time

import mujoco
import numpy as np
import warp as wp

from ._warp import resolve_device
from .character import load_character
from .kernels.dynamics import make_data
from .kernels.integrate import passive_step_kernel


def initial_states(ch, n: int, rng: np.random.Generator, height: float = 3.0):
    """Standing pose lifted to ``height`` (m), joints perturbed within range, random spin."""
    q = np.tile(ch.mj_model.qpos0, (n, 1))
    q[:, 2] = height
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    half = rng.uniform(0, 0.5, (n, 1))
    q[:, 3:7] = np.hstack([np.cos(half), np.sin(half) * axis])
    lo, hi = ch.dof_range[6:, 0], ch.dof_range[6:, 1]
    q[:, 7:] = np.clip(rng.uniform(-0.4, 0.4, (n, ch.nv - 6)), lo, hi)
    qd = np.zeros((n, ch.nv))
    qd[:, :3] = rng.normal(scale=0.5, size=(n, 3))
    qd[:, 3:6] = rng.normal(scale=1.5, size=(n, 3))
    qd[:, 6:] = rng.normal(scale=2.0, size=(n, ch.nv - 6))
    return q, qd


def _com_and_angmom(ch, q, qd):
    """MuJoCo's whole-body CoM position, CoM velocity and angular momentum about the CoM."""
    m, d = ch.mj_model, mujoco.MjData(ch.mj_model)
    out = np.zeros((len(q), 9))
    for i in range(len(q)):
        d.qpos[:], d.qvel[:] = q[i], qd[i]
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        out[i] = np.concatenate([d.subtree_com[1], d.subtree_linvel[1], d.subtree_angmom[1]])
    return out[:, :3], out[:, 3:6], out[:, 6:]


def run_check(instances: int = 1024, duration: float = 0.5, dt: float = 1e-3, device=None, seed: int = 0,
             out=None) -> dict:
    out = out or sys.stdout
    ch = load_character("humanoid")
    dev = resolve_device(device)
    q0, qd0 = initial_states(ch, instances, np.random.default_rng(seed))
    m = ch.device_model(dev)
    d = make_data(m, instances, dev)
    q = wp.array(q0.astype(np.float32), dtype=float, device=dev)
    qd = wp.array(qd0.astype(np.float32), dtype=float, device=dev)
    qdd = wp.zeros((instances, ch.nv), dtype=float, device=dev)
    no_xfrc = wp.zeros((1, 1, 1), dtype=float, device=dev)
    steps = int(round(duration / dt))
    args = [m, d, q, qd, no_xfrc, 0, qdd, dt]
    wp.launch(passive_step_kernel, dim=instances, inputs=args, device=dev)  # compile outside the clock
    wp.copy(q, wp.array(q0.astype(np.float32), dtype=float, device=dev))
    wp.copy(qd, wp.array(qd0.astype(np.float32), dtype=float, device=dev))
    wp.synchronize_device(dev)
    t0 = time.perf_counter()
    for _ in range(steps):
        wp.launch(passive_step_kernel, dim=instances, inputs=args, device=dev)
    wp.synchronize_device(dev)
    wall = time.perf_counter() - t0
    q1, qd1 = q.numpy().astype(np.float64), qd.numpy().astype(np.float64)
    finite = np.all(np.isfinite(q1), axis=1) & np.all(np.isfinite(qd1), axis=1)
    t = steps * dt
    c0, v0, L0 = _com_and_angmom(ch, q0, qd0)
    c1, _, L1 = _com_and_angmom(ch, q1[finite], qd1[finite])
    ballistic = c0[finite] + v0[finite] * t + 0.5 * ch.gravity * t**2
    com_dev = np.linalg.norm(c1 - ballistic, axis=1).max()
    rel = np.linalg.norm(L1 - L0[finite], axis=1) / np.linalg.norm(L0[finite], axis=1)
    drift, drift_median = rel.max(), np.median(rel)
    summary = dict(instances=instances, steps=steps, device=dev, wall_s=wall,
                   instance_steps_per_s=instances * steps / wall, com_deviation_m=com_dev,
                   angmom_drift=drift, angmom_drift_median=drift_median, non_finite=int((~finite).sum()))
    print(f"warpanim check: {instances} passive humanoids ({ch.nv} DOF, {ch.body_mass[0].sum():.0f} kg) "
          f"tumbling in free fall for {t:g} s at dt = {dt * 1e3:g} ms on {dev}", file=out)
    print(f"  simulated         {steps} steps in {wall:.2f} s: {summary['instance_steps_per_s']:,.0f} "
          "instance-steps/s", file=out)
    print(f"  centre of mass    largest deviation from the ballistic path: {com_dev * 1e3:.2f} mm", file=out)
    print(f"  angular momentum  about the CoM, relative drift: median {drift_median * 100:.3f} %, largest "
          f"{drift * 100:.3f} % (MuJoCo's mj_subtreeVel on warpanim's states; first-order in dt)", file=out)
    print(f"  failed instances  {summary['non_finite']} (non-finite state)", file=out)
    print("  (keyframed, muscle-driven characters on the ground: wa.Simulation and scenes: warpanim run)",
          file=out)
    return summary
