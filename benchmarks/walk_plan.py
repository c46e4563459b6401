"""Is a point-mass walking plan walkable by the built-in humanoid? Its full-body ZMP, and MuJoCo.

    python benchmarks/walk_plan.py [--stride 0.6] [--step 0.55] [--steps 6]

The plan (one humanoid, body scale 1): footsteps left first, ``stride`` m per two steps; the ZMP
at the stance sole's middle in single support and moving linearly in double support (25 % of
each ``step``); the CoM of the linear inverted pendulum over that ZMP (the divergent component
by backward recursion, the CoM integrated forward from rest). Its poses: the legs by the
closed-form IK of motions/legs.py with the pelvis upright and placed so that the whole body's CoM
is on the plan, the swing foot on a minimum-jerk path 5 cm high, a stance foot that the straight
leg cannot reach rolled about its toe edge (heel off).

Measured, in the single supports:
* how far the full-body ZMP of those poses (``wa.dynamics.zmp``, velocities and accelerations
  by finite differences) is from the plan's ZMP, before and after correcting the planned CoM by
  the pendulum's response to that error (Kajita et al. 2003, the second stage; 3 iterations).
  The finite differences spike where a leg reaches the IK's reach (a kink in the motion), so the
  table gives the median, the 90th percentile and the share within 2 cm, not the maximum;
* the peer, MuJoCo (float64, its own contacts): the poses played open loop through stiff position
  servos (kp 3000 N m/rad, kv 60 N m s/rad, implicit integration), at the contacts' default
  damping ratio 1 and at 0.3 and 0.1, the latter close to warpanim's penalty contact (about 0.1
  vertically under the humanoid's weight); the steps begun before the pelvis drops below 0.75 m
  (or the plan ends), and how far the root got of the plan's advance by then;
* warpanim's own simulation (its muscles and penalty contact) playing the same poses open loop,
  each joint keyed every 10 ms to the pose 40 ms ahead: the same two numbers.
Prints a table and appends it to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import mujoco
import numpy as np

import warpanim as wa
from warpanim.dynamics import forward_kinematics, set_down, zmp
from warpanim.motions.legs import JOINTS, SIDE_SIGN, centre_of_mass, leg_ik, segments

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from capability import UPRIGHT_Z  # noqa: E402
from report import report  # noqa: E402

DT = 0.005  # s, the plan's grid
G = 9.81
SETTLE, SHIFT, DS, LIFT = 1.0, 0.6, 0.25, 0.05  # s, s, share of a step, m
MID, TOE = 0.05, np.array([0.209, 0.068])  # m: the sole's middle ahead of the ankle; its front edge


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u)


class Plan:
    def __init__(self, ch, q0, stride, step, steps):
        self.ch, self.q0, self.N, self.T = ch, q0, steps, step
        self.l1, self.l2, self.hy = (float(a[0]) for a in segments(ch, np.zeros(1, int)))
        x = forward_kinematics(ch, q0[None]).astype(float)[0]
        fl, fr = x[ch.body_names.index("foot_l"), :3], x[ch.body_names.index("foot_r"), :3]
        self.zg, self.c0 = min(fl[2], fr[2]), centre_of_mass(ch, x[None], np.zeros(1, int))[0]
        s = stride / 2
        feet = [fl[:2], fr[:2]]  # 0: left, 1: right at the start; k + 2: the footfall of step k
        for k in range(steps):
            feet.append(np.array([0.5 * (fl[0] + fr[0]) + min(k + 1, steps - 1) * s, (fl if k % 2 == 0 else fr)[1]]))
        self.feet = np.array(feet)
        self.Tss = (1 - DS) * step
        self.t0 = SETTLE + SHIFT
        self.t = np.arange(0.0, self.t0 + steps * step + 1.0, DT)
        self.H = min(np.sqrt((0.985 * (self.l1 + self.l2)) ** 2 - (0.5 * s + 0.03) ** 2), 0.975 * (self.l1 + self.l2))
        self.w = np.sqrt(G / self.c0[2])
        mid = np.array([MID, 0.0])
        pts, ts = [self.c0[:2], self.c0[:2], self.feet[1] + mid], [0.0, SETTLE, self.t0]
        for k in range(steps):
            pts.append(self.feet[k + 1] + mid)
            ts.append(self.t0 + k * step + self.Tss)
            last = k == steps - 1
            pts.append(0.5 * (self.feet[k + 1] + self.feet[k + 2]) + mid if last else self.feet[k + 2] + mid)
            ts.append(self.t0 + (k + 1) * step)
        pts = np.array(pts)
        self.zmp = np.stack([np.interp(self.t, ts, pts[:, 0]), np.interp(self.t, ts, pts[:, 1])], 1)
        self.com = self.pendulum(self.zmp, self.c0[:2])

    def pendulum(self, p, c0):
        """CoM [T, 2] of the inverted pendulum whose ZMP is p [T, 2], from c0 at rest."""
        a = np.exp(-self.w * DT)
        xi = np.empty_like(p)
        xi[-1] = p[-1]
        for k in range(len(p) - 2, -1, -1):
            xi[k] = p[k] + a * (xi[k + 1] - p[k])
        c = np.empty_like(p)
        c[0] = c0
        for k in range(len(p) - 1):
            c[k + 1] = xi[k] + a * (c[k] - xi[k])
        return c

    def phase(self):
        k = np.floor((self.t - self.t0) / self.T).astype(int)
        k = np.where(self.t < self.t0, -1, np.minimum(k, self.N))
        return k, self.t - self.t0 - k * self.T

    def progress(self, i, advance):
        """'steps (m)': the steps begun by grid time i, and how far the root got (m) of the plan's
        advance by then."""
        k, _ = self.phase()
        return f"{int(np.clip(k[i], 0, self.N))} ({advance:.2f} of {self.com[i, 0] - self.com[0, 0]:.2f} m)"

    def single_support(self):
        k, tau = self.phase()
        return (k >= 0) & (k < self.N) & (tau < self.Tss)

    def poses(self):
        """q [T, nq] along the plan."""
        ch, n = self.ch, len(self.t)
        k, tau = self.phase()
        kk = np.clip(k, 0, self.N - 1)
        swing = np.where(self.single_support(), kk % 2, -1)  # 0 left, 1 right
        landed = np.where(k < 0, 1, np.minimum(np.where(tau >= self.Tss, kk + 2, kk + 1), self.N + 1))
        u = np.clip(tau / self.Tss, 0, 1)
        swing_xy = self.feet[kk] + smooth(u)[:, None] * (self.feet[kk + 2] - self.feet[kk])
        swing_z = self.zg + LIFT * 64 * u ** 3 * (1 - u) ** 3
        hip_z = self.zg + self.H
        pelvis = self.com.copy()
        for _ in range(3):  # the pelvis where the whole body's CoM is on the plan
            q = np.repeat(self.q0[None], n, 0)
            for j, s in enumerate("lr"):
                last = np.where(landed % 2 == j, landed, landed - 1)
                ank = np.concatenate([self.feet[last], np.full((n, 1), self.zg)], 1)
                sw = swing == j
                ank[sw, :2], ank[sw, 2] = swing_xy[sw], swing_z[sw]
                hip = np.concatenate([pelvis + [0.0, SIDE_SIGN[s] * self.hy], np.full((n, 1), hip_z)], 1)
                ank, beta = heel_off(ank, hip, 0.99 * (self.l1 + self.l2), ~sw & (k >= 0))
                d = ank - hip
                angles = leg_ik(d[:, 0], d[:, 1], d[:, 2], np.full(n, self.l1), np.full(n, self.l2), s)
                for name, a in zip(JOINTS, angles):
                    q[:, self.adr(f"{name}_{s}")] = a
                q[:, self.adr(f"ankle_flex_{s}")] -= beta
            q[:, :2], q[:, 2], q[:, 3:7] = pelvis, hip_z, [1.0, 0.0, 0.0, 0.0]
            x = forward_kinematics(ch, q).astype(float)
            pelvis = pelvis + self.com - centre_of_mass(ch, x, np.zeros(n, int))[:, :2]
        return q

    def adr(self, dof):
        ch = self.ch
        return ch.jnt_qposadr[ch.dof_jnt[ch.dof_index(dof)]]

    def zmp_error(self, q):
        """Full-body ZMP of poses q [T, nq] minus the plan's, [T, 2] m."""
        qd = np.zeros((len(q), self.ch.nv))
        qd[:, :3] = np.gradient(q[:, :3], DT, axis=0)
        qd[:, 6:] = np.gradient(q[:, 7:], DT, axis=0)
        return zmp(self.ch, q, qd, np.gradient(qd, DT, axis=0), ground_z=0.0) - self.zmp

    def correct(self, error):
        """Second stage: move the planned CoM by the pendulum's response to -error (spikes of the
        finite differences at contact switches clipped at 10 cm)."""
        self.com = self.com + self.pendulum(-np.clip(error, -0.1, 0.1), np.zeros(2))


def heel_off(ank, hip, reach, stance):
    """Stance ankles [n, 3] farther than reach (m) from their hips [n, 3] raised by rolling the
    foot about its toe edge: (ankles, heel-up angles beta [n] rad), by bisection on beta."""
    toe = ank + [TOE[0], 0.0, -TOE[1]]

    def at(b):
        return toe + np.stack([-TOE[0] * np.cos(b) + TOE[1] * np.sin(b), 0 * b, TOE[1] * np.cos(b) + TOE[0] * np.sin(b)], 1)
    lo, hi = np.zeros(len(ank)), np.ones(len(ank))
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        far = np.linalg.norm(at(mid) - hip, axis=1) > reach
        lo, hi = np.where(far, mid, lo), np.where(far, hi, mid)
    beta = np.where(stance & (np.linalg.norm(ank - hip, axis=1) > reach), hi, 0.0)
    return np.where(beta[:, None] > 0, at(beta), ank), beta


def play_in_mujoco(ch, plan, q, dampratio):
    """Steps taken open loop through stiff position servos before the pelvis drops below 0.75 m."""
    spec = mujoco.MjSpec.from_file(str(pathlib.Path(wa.__file__).parent / "characters" / "humanoid.xml"))
    for a in list(spec.actuators):
        spec.delete(a)
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_HINGE:
            a = spec.add_actuator()
            a.name, a.target, a.trntype = j.name, j.name, mujoco.mjtTrn.mjTRN_JOINT
            a.gaintype, a.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
            a.gainprm[0], a.biasprm[:3], a.ctrllimited = 3000.0, [0.0, -3000.0, -60.0], False
    m = spec.compile()
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    m.geom_solref[:, 1] = dampratio
    d = mujoco.MjData(m)
    d.qpos[:] = q[0]
    cols = [m.jnt_qposadr[m.actuator_trnid[i, 0]] for i in range(m.nu)]
    i = 0
    while d.time < plan.t[-1] and d.qpos[2] >= UPRIGHT_Z:
        i = min(int(d.time / DT), len(q) - 1)
        d.ctrl[:] = q[i, cols]
        mujoco.mj_step(m, d)
    return plan.progress(i, d.qpos[0] - q[0, 0])


def play_in_warpanim(ch, plan, q):
    """Steps taken by warpanim's simulation (its muscles, its contact) playing the poses open loop:
    at every tick of 10 ms each joint is keyed to the pose 40 ms ahead."""
    from warpanim.conditions import Elapsed
    from warpanim.movement import ElementaryMovement
    joints = [name for k, name in enumerate(ch.dof_names) if ch.jnt_type[ch.dof_jnt[k]] != 0]
    cols = {name: ch.jnt_qposadr[ch.dof_jnt[ch.dof_index(name)]] for name in joints}
    lead = 0.04

    class Replay(ElementaryMovement):
        name, dofs, feedback = "replay", tuple(joints), True
        final = Elapsed(at_least=1.0, relative=True)

        def duration(self, params):
            return np.array([plan.t[-1]])

        def keys(self, t, state, params):
            i = np.clip(np.round((t + lead) / DT).astype(int), 0, len(q) - 1)
            return {name: (np.full((len(t), 1), lead), q[i, c][:, None]) for name, c in cols.items()}

    sim = wa.Simulation(ch, 1, device="cpu")
    sim.set_state(q[:1], np.zeros((1, ch.nv)))
    sched = wa.Scheduler(sim, Replay(), tick=0.01)
    while sim.time < plan.t[-1] - 0.05 and sim.q[0, 2] >= UPRIGHT_Z and sim.status[0] == 0:
        sched.run(duration=0.05)
    return plan.progress(min(int(sim.time / DT), len(q) - 1), sim.q[0, 0] - q[0, 0])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stride", type=float, default=0.6, help="m per two steps")
    p.add_argument("--step", type=float, default=0.55, help="s per step")
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    t_wall = time.perf_counter()
    ch = wa.load_character("humanoid")
    q0 = set_down(ch, ch.rest_pose(), 5e-4)[0]
    plan = Plan(ch, q0, args.stride, args.step, args.steps)
    ss = plan.single_support()
    rows, played = [], {}
    for iteration in range(4):
        q = plan.poses()
        err = np.linalg.norm(plan.zmp_error(q)[ss], axis=1)
        label = "as planned" if iteration == 0 else f"corrected x {iteration}"
        rows.append((label, *np.percentile(err, [50, 90]), np.mean(err < 0.02)))
        if iteration in (0, 3):
            played[label] = [play_in_mujoco(ch, plan, q, r) for r in (1.0, 0.3, 0.1)] + [play_in_warpanim(ch, plan, q)]
        if iteration < 3:
            plan.correct(plan.zmp_error(q))
    lines = ["| CoM plan | full-body ZMP off the plan in single support: median / 90th percentile (cm) | "
             "within 2 cm | MuJoCo open loop, steps (root advance of the plan's) at contact damping ratio 1 / 0.3 / 0.1 "
             "| warpanim open loop |", "|---|---|---|---|---|"]
    for label, p50, p90, near in rows:
        mj = " / ".join(str(s) for s in played[label][:3]) if label in played else ""
        own = str(played[label][3]) if label in played else ""
        lines.append(f"| {label} | {100 * p50:.1f} / {100 * p90:.1f} | {100 * near:.0f} % | {mj} | {own} |")
    lines += ["", f"Wall time: {time.perf_counter() - t_wall:.0f} s."]
    report("walk plan", "CPU (numpy, MuJoCo)", "walk_plan.py", argv,
           f"A point-mass walking plan for the built-in humanoid (stride {args.stride:g} m per two steps, "
           f"{args.step:g} s per step, {args.steps} steps), its full-body ZMP and its open-loop playback in MuJoCo and in warpanim "
           "(docstring).", lines, not args.no_results)


if __name__ == "__main__":
    main()
