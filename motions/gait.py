"""The gait plan of the library's ``walk`` (walk.py): footsteps, a point-mass CoM, full-body poses.

For m walks at once of one humanoid variant (body scale from its character), from its standing
pose q0: footsteps left first, ``stride`` m per two steps (a gait cycle; ``stride / 2`` per
step), the last step closing beside the other foot; the ZMP at the stance sole's middle in
single support and moving linearly in double support (DS of each ``step``); the CoM of the
linear inverted pendulum over that ZMP (the divergent component by backward recursion, the CoM
integrated forward from rest). Its poses: the legs by the closed-form IK of legs.py with the
pelvis upright and placed so that the whole body's CoM is on the plan, a stance foot that the
straight leg cannot reach rolled about its toe edge (heel off), the swing foot on a quintic from
where and how fast it left the ground (still rolled) to its footfall at rest, LIFT m high at
mid-swing, unrolling as it goes; the hips go down from standing to the walk's height over the
settle time and up again after the last step. ``corrected`` moves the planned CoM by the
pendulum's response to the full-body ZMP's error three times (Kajita et al. 2003, the second
stage). Times in s on a grid of DT, lengths in m, world axes of the plan: X forward, Z up, the
feet's middle at the origin's XY where q0 puts them. benchmarks/walk_plan.py measures the plan
(its ZMP, MuJoCo playing it).
"""

from __future__ import annotations

import numpy as np

from ..dynamics import centre_of_mass, forward_kinematics, zmp
from .legs import JOINTS, SIDE_SIGN, leg_ik, segments

DT = 0.005  # s, the plan's grid
G = 9.81
SETTLE, SHIFT, LIFT = 1.0, 0.6, 0.05  # s standing, s shifting onto the right foot, m of swing height
DS = 0.1  # share of each step in double support (0.25 before: 72 % against 81 % of 64 variants walk 4 m)
RISE = 0.5  # s: standing up straight after the last step
MID, TOE = 0.05, np.array([0.209, 0.068])  # m: the sole's middle ahead of the ankle; its front edge


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u)


class Plan:
    """The plans of m walks for a character of one variant standing at q0 [nq]: ``stride`` [m] m
    per two steps, ``step`` [m] s per step, ``steps`` [m] steps, ``settle`` s standing before the
    weight shift, ``lead`` [m] m (or one for all): the CoM at the start ahead of q0's, at rest
    there over the settle (a walker that starts leaning forward, as ``stand`` leaves it, is
    planned from where its CoM is). Arrays have a leading plan axis on one time grid ``t`` [G]
    (s, DT apart) that runs a little past the longest plan's end; a plan that ends sooner holds
    its last pose. A plan up to its end does not depend on the others made with it (nor on how
    long the grid runs past it)."""

    def __init__(self, ch, q0, stride, step, steps, settle=SETTLE, lead=0.0):
        stride, step = np.atleast_1d(np.asarray(stride, float)), np.atleast_1d(np.asarray(step, float))
        steps = np.broadcast_to(np.atleast_1d(np.asarray(steps, int)), stride.shape)
        self.ch, self.q0, self.N, self.T, self.m = ch, q0, steps, step, len(stride)
        self.l1, self.l2, self.hy = (float(a[0]) for a in segments(ch, np.zeros(1, int)))
        scale = float(ch.body_scale[0])  # the sole's dimensions and the swing's height scale with the body
        self.toe, self.lift = TOE * scale, LIFT * scale
        x = forward_kinematics(ch, q0[None]).astype(float)[0]
        fl, fr = x[ch.body_names.index("foot_l"), :3], x[ch.body_names.index("foot_r"), :3]
        self.zg, self.c0 = min(fl[2], fr[2]), centre_of_mass(ch, q0[None]).astype(float)[0]
        s, M = stride / 2, int(steps.max())
        # feet [m, M + 2, 2]: 0 the left, 1 the right at the start; k + 2 the footfall of step k (the
        # last one beside the other foot; repeated past a plan's last step)
        k = np.minimum(np.arange(M)[None], steps[:, None] - 1)
        ahead = 0.5 * (fl[0] + fr[0]) + np.minimum(k + 1, steps[:, None] - 1) * s[:, None]
        self.feet = np.concatenate([np.broadcast_to([fl[:2], fr[:2]], (self.m, 2, 2)),
                                    np.stack([ahead, np.where(k % 2 == 0, fl[1], fr[1])], -1)], 1)
        self.Tss = (1 - DS) * step
        self.settle, self.t0 = settle, settle + SHIFT
        self.end = self.t0 + steps * step + 1.0  # s, each plan's
        # past the longest end by two grid points, so that every plan's finite differences up to
        # its own end are central ones (rates)
        self.t = np.arange(0.0, self.end.max() + 2.5 * DT, DT)
        self.H = np.minimum(np.sqrt((0.985 * (self.l1 + self.l2)) ** 2 - (0.5 * s + 0.03 * scale) ** 2),
                            0.975 * (self.l1 + self.l2))
        self.w = np.sqrt(G / self.c0[2])
        # where each plan's CoM starts, at rest: q0's, moved forward by lead
        self.start = self.c0[:2] + np.stack([np.broadcast_to(lead, stride.shape), 0 * stride], 1)
        mid = np.array([MID * scale, 0.0])
        self.zmp = np.zeros((self.m, len(self.t), 2))
        for i in range(self.m):
            n, f = steps[i], self.feet[i]
            pts, ts = [self.start[i], self.start[i], f[1] + mid], [0.0, settle, self.t0]
            for j in range(n):
                pts += [f[j + 1] + mid, 0.5 * (f[j + 1] + f[j + 2]) + mid if j == n - 1 else f[j + 2] + mid]
                ts += [self.t0 + j * step[i] + self.Tss[i], self.t0 + (j + 1) * step[i]]
            pts = np.array(pts)
            self.zmp[i] = np.stack([np.interp(self.t, ts, pts[:, 0]), np.interp(self.t, ts, pts[:, 1])], 1)
        self.com = self.pendulum(self.zmp, self.start)

    def pendulum(self, p, c0):
        """CoM [m, G, 2] of the inverted pendulums whose ZMPs are p [m, G, 2], from c0 [2] or [m, 2] at rest."""
        a = np.exp(-self.w * DT)
        xi = np.empty_like(p)
        xi[:, -1] = p[:, -1]
        for k in range(p.shape[1] - 2, -1, -1):
            xi[:, k] = p[:, k] + a * (xi[:, k + 1] - p[:, k])
        c = np.empty_like(p)
        c[:, 0] = c0
        for k in range(p.shape[1] - 1):
            c[:, k + 1] = xi[:, k] + a * (c[:, k] - xi[:, k])
        return c

    def phase(self):
        """(k, tau) [m, G]: the step under way (-1 before the first, N after the last) and the time
        since it began (s)."""
        T, N = self.T[:, None], self.N[:, None]
        k = np.floor((self.t - self.t0) / T).astype(int)
        k = np.where(self.t < self.t0, -1, np.minimum(k, N))
        return k, self.t - self.t0 - k * T

    def single_support(self):
        k, tau = self.phase()
        return (k >= 0) & (k < self.N[:, None]) & (tau < self.Tss[:, None])

    def poses(self):
        """q [m, G, nq] along the plans."""
        ch, m, n = self.ch, self.m, len(self.t)
        N, Tss, rows = self.N[:, None], self.Tss[:, None], np.arange(m)[:, None]
        k, tau = self.phase()
        kk = np.clip(k, 0, N - 1)
        swing = np.where(self.single_support(), kk % 2, -1)  # 0 left, 1 right
        # the latest footfall's index into feet (after the last step, that step's)
        landed = np.where(k < 0, 1, np.where(k >= N, N + 1, np.where(tau >= Tss, kk + 2, kk + 1)))
        u = np.clip(tau / Tss, 0, 1)[..., None]
        lift = self.lift * 64 * u[..., 0] ** 3 * (1 - u[..., 0]) ** 3
        # quintic Hermite weights: from where and how fast the foot left the ground to the footfall
        # at rest, without a jump in acceleration at either end
        h_start, h_speed = 1 - smooth(u), (u - 6 * u ** 3 + 8 * u ** 4 - 3 * u ** 5) * Tss[..., None]
        lift_off = np.clip(np.arange(n) - np.round(tau / DT).astype(int) - 1, 1, n - 1)  # grid index before the swing
        ground = np.full((m, n, 1), self.zg)
        target = np.concatenate([self.feet[rows, kk + 2], ground], -1)
        # the hips lowered from standing (q0) to the walk's height H over the settle time, and
        # raised again after the last step (a crouched double stance falls back), to 0.985 of
        # the legs' length (farther, heel_off would lift the heels)
        H = self.H[:, None]
        rise = smooth((self.t - self.t0 - N * self.T[:, None]) / RISE) * (0.985 * (self.l1 + self.l2) - H)
        hip_z = self.zg + H + (self.q0[2] - self.zg - H) * (1 - smooth(self.t / self.settle)) + rise
        pelvis = self.com.copy()
        flat = lambda a: a.reshape(m * n, *a.shape[2:])  # noqa: E731
        for _ in range(3):  # the pelvis where the whole body's CoM is on the plan
            q = np.repeat(np.repeat(self.q0[None, None], m, 0), n, 1)
            for j, s in enumerate("lr"):
                last = np.where(landed % 2 == j, landed, landed - 1)
                ank = np.concatenate([self.feet[rows, last], ground], -1)
                sw = swing == j
                hip = np.concatenate([pelvis + [0.0, SIDE_SIGN[s] * self.hy], hip_z[..., None]], -1)
                ank, beta = heel_off(flat(ank), flat(hip), 0.99 * (self.l1 + self.l2), flat(k >= 0), self.toe)
                ank, beta = ank.reshape(m, n, 3), beta.reshape(m, n)
                # the swing starts where the foot left the ground (rolled onto its toe) and unrolls
                start, b0 = ank[rows, lift_off], beta[rows, lift_off]
                v0, r0 = (start - ank[rows, lift_off - 1]) / DT, (b0 - beta[rows, lift_off - 1]) / DT
                path = target + h_start * (start - target) + h_speed * v0
                ank[sw] = path[sw] + lift[sw][:, None] * [0.0, 0.0, 1.0]
                beta[sw] = (h_start[..., 0] * b0 + h_speed[..., 0] * r0)[sw]
                d = flat(ank - hip)
                angles = leg_ik(d[:, 0], d[:, 1], d[:, 2], np.full(m * n, self.l1), np.full(m * n, self.l2), s)
                for name, a in zip(JOINTS, angles):
                    q[..., ch.qpos_column(f"{name}_{s}")] = a.reshape(m, n)
                q[..., ch.qpos_column(f"ankle_flex_{s}")] -= beta
            q[..., :2], q[..., 2], q[..., 3:7] = pelvis, hip_z, [1.0, 0.0, 0.0, 0.0]
            pelvis = pelvis + self.com - centre_of_mass(ch, flat(q))[:, :2].reshape(m, n, 2)
        return q

    def zmp_error(self, q):
        """Full-body ZMP of poses q [m, G, nq] minus the plans', [m, G, 2] m."""
        qd, qdd = rates(q)
        flat = lambda a: a.reshape(-1, a.shape[-1])  # noqa: E731
        return zmp(self.ch, flat(q), flat(qd), flat(qdd), ground_z=0.0).reshape(q.shape[:2] + (2,)) - self.zmp

    def correct(self, error):
        """Second stage: move the planned CoM by the pendulum's response to -error [m, G, 2] (spikes
        of the finite differences at contact switches clipped at 10 cm), each plan's error taken
        up to its own end only: past it, the error of a plan held still or of a grid's end is
        no error of its motion."""
        mine = (self.t[None] <= self.end[:, None])[..., None]
        self.com = self.com + self.pendulum(-np.where(mine, np.clip(error, -0.1, 0.1), 0.0), np.zeros(2))


def rates(q):
    """qd, qdd [..., G, nv] of poses q [..., G, nq] on the plan's grid by finite differences (the
    root upright: its angular rates 0)."""
    qd = np.zeros(q.shape[:-1] + (q.shape[-1] - 1,))
    qd[..., :3], qd[..., 6:] = np.gradient(q[..., :3], DT, axis=-2), np.gradient(q[..., 7:], DT, axis=-2)
    return qd, np.gradient(qd, DT, axis=-2)


def heel_off(ank, hip, reach, stance, toe=TOE):
    """Stance ankles [n, 3] farther than reach (m) from their hips [n, 3] raised by rolling the
    foot about its toe edge: (ankles, heel-up angles beta [n] rad, at most 1), the least roll
    that brings the ankle within reach. The ankle turns on a circle about the edge, so its
    squared distance from the hip is that of the edge plus toe's, plus 2 (A cos beta + B sin
    beta): closed form."""
    edge = ank + [toe[0], 0.0, -toe[1]]
    d = edge - hip
    a, b = toe[1] * d[:, 2] - toe[0] * d[:, 0], toe[1] * d[:, 0] + toe[0] * d[:, 2]
    c, r = 0.5 * (reach ** 2 - (d * d).sum(1) - toe @ toe), np.hypot(a, b)
    # within reach again where A cos beta + B sin beta falls to c: beta - atan2(B, A) = acos(c / r)
    first = np.arctan2(b, a) + np.arccos(np.clip(c / np.maximum(r, 1e-12), -1.0, 1.0))
    far = stance & (np.linalg.norm(ank - hip, axis=1) > reach)
    beta = np.where(far, np.where(np.abs(c) <= r, np.clip(first, 0.0, 1.0), 1.0), 0.0)
    at = edge + np.stack([toe[1] * np.sin(beta) - toe[0] * np.cos(beta), 0 * beta,
                          toe[1] * np.cos(beta) + toe[0] * np.sin(beta)], 1)
    return np.where(beta[:, None] > 0, at, ank), beta


def corrected(ch, q0, stride, step, steps, settle=SETTLE, lead=0.0):
    """A plan corrected three times, and its poses."""
    plan = Plan(ch, q0, stride, step, steps, settle, lead)
    for _ in range(3):
        plan.correct(plan.zmp_error(plan.poses()))
    return plan, plan.poses()
