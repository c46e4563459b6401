"""Is a point-mass walking plan walkable by the built-in humanoid? Its full-body ZMP, and MuJoCo.

    python benchmarks/walk_plan.py [--stride 0.6] [--step 0.55] [--steps 6]
    python benchmarks/walk_plan.py --variants 256 --steps 12 [--peer 32] [--device cuda:0]

The plan (one humanoid, body scale 1) is the library walk's (motions/gait.py): footsteps left
first, ``stride`` m per two steps, a linear-inverted-pendulum CoM over a ZMP at the stance sole,
full-body poses by the closed-form leg IK with the whole body's CoM on the plan.

Measured, in the single supports:
* how far the full-body ZMP of those poses (``wa.dynamics.zmp``, velocities and accelerations
  by finite differences) is from the plan's ZMP, before and after correcting the planned CoM by
  the pendulum's response to that error (Kajita et al. 2003, the second stage; 3 iterations).
  The finite differences spike where a leg reaches the IK's reach (a kink in the motion), so the
  table gives the median, the 90th percentile and the share within 2 cm, not the maximum;
* the peer, MuJoCo (float64), playing the poses open loop:
  - through stiff position servos (kp 3000 N m/rad, kv 60 N m s/rad, implicit integration) on
    MuJoCo's own contacts at their default damping ratio 1 and at 0.3 and 0.1;
  - through the same servos on warpanim's penalty contact (tests/mjref.py's ``PenaltyContact``:
    the model of kernels/contact.py with ContactParams' defaults on the foot boxes' corners,
    explicit, 1 ms);
  - on warpanim's penalty contact with warpanim's tracking (``warpanim_control``: hybrid inverse
    dynamics with the contact forces taken as given, the quintic re-interpolation toward the plan
    80 ms ahead, the commanded p'' filtered over 50 ms) and ideal actuators;
  each: the steps begun before the pelvis drops below 0.75 m (or the plan ends), and how far the
  root got of the plan's advance by then;
* warpanim's own simulation (its muscles and penalty contact) playing the same poses open loop,
  each joint keyed at every tick of 10 ms to the poses 20 to 160 ms ahead: the same two numbers.
With --variants n: n plans (stride U(0.4, 0.8) m, step U(0.45, 0.65) s, body scale 1; seeded)
played together in one warpanim simulation of n instances on --device, and the first --peer of
them in MuJoCo (its contacts at damping ratio 1 through the servos; warpanim's contact and
tracking), one plan per CPU core: the share that take every step, and the steps taken; warpanim
both open loop and with the lateral feedback of ``play_in_warpanim`` (--lateral kd).
Prints a table and appends it to benchmarks/RESULTS.md.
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
from warpanim.dynamics import centre_of_mass_velocity, set_down
from warpanim.motions.gait import DT, Plan, corrected, rates
from warpanim.motions.legs import SIDE_SIGN

sys.path.insert(0, str(pathlib.Path(__file__).parent))
sys.path.insert(0, str(pathlib.Path(__file__).parent.parent / "tests"))
from capability import UPRIGHT_Z  # noqa: E402
from mjref import PenaltyContact  # noqa: E402
from report import report  # noqa: E402


def progress(plan, i, advance):
    """'steps (m)': the steps begun by grid time i, and how far the root got (m) of the plan's
    advance by then."""
    k, _ = plan.phase()  # a plan of one walk
    return f"{int(np.clip(k[0, i], 0, plan.N[0]))} ({advance:.2f} of {plan.com[0, i, 0] - plan.com[0, 0, 0]:.2f} m)"


def mujoco_humanoid(servos):
    """The humanoid in MuJoCo: its motors replaced by stiff position servos (kp 3000 N m/rad, kv
    60 N m s/rad) or removed (servos False: joint torques are applied as forces)."""
    spec = mujoco.MjSpec.from_file(str(pathlib.Path(wa.__file__).parent / "characters" / "humanoid.xml"))
    for a in list(spec.actuators):
        spec.delete(a)
    for j in spec.joints:
        if servos and j.type == mujoco.mjtJoint.mjJNT_HINGE:
            a = spec.add_actuator()
            a.name, a.target, a.trntype = j.name, j.name, mujoco.mjtTrn.mjTRN_JOINT
            a.gaintype, a.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
            a.gainprm[0], a.biasprm[:3], a.ctrllimited = 3000.0, [0.0, -3000.0, -60.0], False
    m = spec.compile()
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return m


def warpanim_control(m, d, q, qd, qdd, H=0.08):
    """A closure giving MuJoCo warpanim's tracking (kernels/step.py): hybrid inverse dynamics of the
    commanded joint accelerations with the free root unactuated and the contact forces in
    qfrc_applied taken as given, the command re-interpolated at every step toward the plan at
    t + H from the actual state and the commanded p'' moved toward the actual one over 50 ms.
    Ideal actuators (no muscle limits). Returns a function adding the joint forces to qfrc_applied."""
    j = np.arange(6, m.nv)
    state = {"cmd": np.zeros(len(j)), "qd": d.qvel[j].copy()}
    M = np.zeros((m.nv, m.nv))

    def control():
        h = m.opt.timestep
        actual = (d.qvel[j] - state["qd"]) / h
        state["qd"] = d.qvel[j].copy()
        a = state["cmd"] + min(h / 0.05, 1.0) * (actual - state["cmd"])
        i = min(int(round((d.time + H) / DT)), len(q) - 1)
        E0 = q[i, j + 1] - d.qpos[j + 1] - d.qvel[j] * H - 0.5 * a * H * H
        E1, E2 = qd[i, j] - d.qvel[j] - a * H, qdd[i, j] - a
        c3 = (10 * E0 - 4 * E1 * H + 0.5 * E2 * H * H) / H ** 3
        c4 = (-15 * E0 + 7 * E1 * H - E2 * H * H) / H ** 4
        c5 = (6 * E0 - 3 * E1 * H + 0.5 * E2 * H * H) / H ** 5
        state["cmd"] = a + h * (6 * c3 + h * (12 * c4 + h * 20 * c5))
        mujoco.mj_fullM(m, d, M)
        acc, bias, f = np.zeros(m.nv), d.qfrc_bias - d.qfrc_passive, d.qfrc_applied.copy()
        acc[j] = state["cmd"]
        acc[:6] = np.linalg.solve(M[:6, :6], f[:6] - bias[:6] - M[:6, 6:] @ acc[j])
        d.qfrc_applied[j] += (M @ acc + bias - f)[j]
    return control


def play_in_mujoco(ch, plan, q, dampratio=None, control="servos"):
    """Steps taken open loop in MuJoCo before the pelvis drops below 0.75 m: through stiff
    position servos or warpanim's tracking (``control``), on MuJoCo's contacts at ``dampratio``
    or (None) on warpanim's penalty contact, at warpanim's step of 1 ms."""
    m = mujoco_humanoid(control == "servos")
    if dampratio is not None:
        m.geom_solref[:, 1] = dampratio
    else:
        m.opt.timestep = 1e-3
        contact = PenaltyContact(m, wa.simulation.ContactParams(), "foot_")
    d = mujoco.MjData(m)
    d.qpos[:] = q[0]
    track = warpanim_control(m, d, q, *rates(q)) if control == "warpanim" else None
    cols = [m.jnt_qposadr[m.actuator_trnid[k, 0]] for k in range(m.nu)]
    i = 0
    while d.time < plan.t[-1] and d.qpos[2] >= UPRIGHT_Z:
        i = min(int(d.time / DT), len(q) - 1)
        if dampratio is None:
            mujoco.mj_forward(m, d)
            contact.apply(m, d)
        if track is not None:
            track()
        d.ctrl[:] = q[i, cols]
        mujoco.mj_step(m, d)
    return progress(plan, i, d.qpos[0] - q[0, 0])


def play_in_warpanim(ch, plans, qs, device="cpu", lateral=0.0):
    """Play n plans (the same number of steps) with their poses qs [T_i, nq] open loop in one
    warpanim simulation of n instances (its muscles, its contact): at every tick of 10 ms each
    joint is keyed to the poses 20, 40, ..., 160 ms ahead, past the re-interpolation's preview
    (80 ms; past its last key the ideal trajectory is at rest). Each plan is played as a sequence
    of movements, one per phase (the start in double support, then each step's single and
    double support), each single support declaring its swing foot (ElementaryMovement.swing).
    With lateral = kd (s) > 0, balance feedback: at every tick the stance legs' hip_abd and
    ankle_inv turn together (the foot stays level) to move the pelvis sideways by -kd times the
    CoM's sideways velocity off the plan's (m/s), the damping of `stand`'s balance law.
    Returns per plan the 'steps (m)' of Plan.progress where its pelvis dropped below UPRIGHT_Z
    (or the plan ended)."""
    from warpanim.conditions import Elapsed
    from warpanim.movement import ElementaryMovement
    from warpanim.params import Param
    n, N = len(plans), int(plans[0].N[0])
    joints = [name for k, name in enumerate(ch.dof_names) if ch.jnt_type[ch.dof_jnt[k]] != 0]
    cols = [ch.qpos_column(name) for name in joints]
    lead = 0.02 * np.arange(1, 9)
    length = max(len(q) for q in qs)
    full = np.stack([np.concatenate([q, np.repeat(q[-1:], length - len(q), 0)]) for q in qs])
    Q = full[:, :, cols]
    if lateral:
        plan_vy = np.stack([centre_of_mass_velocity(ch, q, rates(q)[0])[:, 1] for q in full])
        leg = {s: (joints.index(f"hip_abd_{s}"), joints.index(f"ankle_inv_{s}"), SIDE_SIGN[s]) for s in "lr"}
        reach = plans[0].l1 + plans[0].l2
    T, Tss = np.array([pl.T[0] for pl in plans]), np.array([pl.Tss[0] for pl in plans])
    ends = np.array([pl.t[-1] for pl in plans])
    bounds = [np.zeros(n)] + [plans[0].t0 + k * T + d for k in range(N) for d in (0.0, Tss)] + [ends]

    class Phase(ElementaryMovement):
        dofs, feedback = tuple(joints), True
        params = (Param("row", "int", (0, n), 0, "", "which plan"),)
        final = Elapsed(at_least=1.0, relative=True)

        def __init__(self, j):
            self.name, self.start, self.end = f"phase{j}", bounds[j], bounds[j + 1]
            side = "lr"[(j - 1) // 2 % 2] if j % 2 == 1 else ""
            self.swing = ({"l": "left_foot", "r": "right_foot"}[side],) if side else ()
            self.stance = [s for s in "lr" if s != side] if j > 0 else []

        def duration(self, params):
            r = np.asarray(params["row"], int)
            return self.end[r] - self.start[r]

        def keys(self, t, state, params):
            r = np.asarray(params["row"], int)
            i = np.clip(np.round((self.start[r, None] + t[:, None] + lead) / DT).astype(int), 0, length - 1)
            v = Q[r[:, None], i]
            if lateral and self.stance:
                g = np.clip(np.round((self.start[r] + t) / DT).astype(int), 0, length - 1)
                vy = centre_of_mass_velocity(ch, state.q, state.qd)[:, 1]
                shift = -lateral * (vy - plan_vy[r, g])  # m, the pelvis sideways
                v = v.copy()
                for s in self.stance:
                    abd, inv, sign = leg[s]
                    v[:, :, abd] -= (sign * shift / reach)[:, None]
                    v[:, :, inv] -= (sign * shift / reach)[:, None]
            return {name: (np.broadcast_to(lead, i.shape), v[:, :, c]) for c, name in enumerate(joints)}

    phases = [Phase(j) for j in range(len(bounds) - 1)]
    sim = wa.Simulation(ch, n, device=device)
    sim.set_state(np.stack([q[0] for q in qs]), np.zeros((n, ch.nv)))
    plan = wa.CompoundMovement("plan", [phases], merge={"row": [f"{m.name}.row" for m in phases]})
    sched = wa.Scheduler(sim, plan, params={"row": np.arange(n)}, tick=0.01)
    x0 = np.array([q[0, 0] for q in qs])
    fell, advance = np.full(n, np.inf), np.zeros(n)
    while sim.time < ends.max() - 0.05 and np.isinf(fell).any():
        sched.run(duration=0.05)
        q, up = sim.q, np.isinf(fell)
        advance[up] = q[up, 0] - x0[up]
        fell[up & ((q[:, 2] < UPRIGHT_Z) | (sim.status != 0))] = sim.time
    stop = np.minimum(fell, ends)
    return [progress(pl, min(int(stop[i] / DT), len(qs[i]) - 1), advance[i]) for i, pl in enumerate(plans)]


_PEER = {}


def _peer(i):
    ch, plan, q = _PEER["ch"], *_PEER["plans"][i]
    return [int(play_in_mujoco(ch, plan, q, r, c).split()[0]) for r, c in ((1.0, "servos"), (None, "warpanim"))]


def ensemble(args, argv, ch, q0, t_wall):
    """--variants n: n plans (stride U(0.4, 0.8) m, step U(0.45, 0.65) s, body scale 1) played in
    one warpanim simulation on --device; the peer, MuJoCo (its contacts at damping ratio 1 through
    the servos, and warpanim's contact and tracking with ideal actuators), plays the first --peer
    of them on the CPU's cores."""
    import multiprocessing
    rng = np.random.default_rng(args.seed)
    strides, steps = rng.uniform(0.4, 0.8, args.variants), rng.uniform(0.45, 0.65, args.variants)
    plans = [(plan, q[0]) for plan, q in (corrected(ch, q0, a, b, args.steps) for a, b in zip(strides, steps))]
    t_plan = time.perf_counter() - t_wall
    m = min(args.peer, args.variants)
    _PEER.update(ch=ch, plans=plans[:m])
    with multiprocessing.get_context("fork").Pool() as pool:
        peer = np.array(pool.map(_peer, range(m))).reshape(m, 2)
    t_peer = time.perf_counter() - t_wall - t_plan
    t0 = time.perf_counter()
    ours = [np.array([int(r.split()[0]) for r in play_in_warpanim(ch, *zip(*plans), args.device, kd)])
            for kd in (0.0, args.lateral)]
    t_ours = time.perf_counter() - t0
    N = args.steps

    def row(label, taken):
        if not len(taken):
            return f"| {label} | 0 | - | - |"
        return f"| {label} | {len(taken)} | {100 * np.mean(taken == N):.1f} % | {np.mean(taken):.1f} |"
    lines = [f"| player | plans | all {N} steps | steps taken (mean) |", "|---|---|---|---|"]
    for kd, taken in zip((0.0, args.lateral), ours):
        who = f"warpanim ({args.device}), " + (f"lateral feedback kd {kd:g} s" if kd else "open loop")
        lines.append(row(who, taken))
        for lo, hi in ((0.4, 0.533), (0.533, 0.667), (0.667, 0.8)):
            sel = (strides >= lo) & (strides <= hi)
            lines.append(row(f"{who}, stride {lo:.2f} to {hi:.2f} m", taken[sel]))
        lines.append(row(f"{who}, the peer's plans", taken[:m]))
    lines += [row("MuJoCo, its contacts (ratio 1), servos, open loop", peer[:, 0]),
              row("MuJoCo, warpanim's contact and tracking, open loop", peer[:, 1]), "",
              f"Wall time: {time.perf_counter() - t_wall:.0f} s (plans {t_plan:.0f} s, peer {t_peer:.0f} s, "
              f"warpanim {t_ours:.0f} s)."]
    dev = wp.get_device(args.device)
    report("walk plan ensemble", f"{dev.name if dev.is_cuda else 'CPU (1 thread)'}, peer on {multiprocessing.cpu_count()} "
           "CPU cores", "walk_plan.py", argv,
           f"{args.variants} point-mass walking plans of {N} steps for the built-in humanoid, corrected three times, "
           "played open loop and with lateral feedback (docstring, --variants).", lines, not args.no_results)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stride", type=float, default=0.6, help="m per two steps")
    p.add_argument("--step", type=float, default=0.55, help="s per step")
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--variants", type=int, default=0, help="play this many random plans at once instead")
    p.add_argument("--peer", type=int, default=32, help="of which MuJoCo plays this many")
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lateral", type=float, default=0.3, help="kd (s) of the lateral feedback, beside open loop")
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    t_wall = time.perf_counter()
    ch = wa.load_character("humanoid")
    q0 = set_down(ch, ch.rest_pose(), 5e-4)[0]
    if args.variants:
        return ensemble(args, argv, ch, q0, t_wall)
    plan = Plan(ch, q0, args.stride, args.step, args.steps)
    ss = plan.single_support()
    rows, played = [], {}
    for iteration in range(4):
        q = plan.poses()
        err = np.linalg.norm(plan.zmp_error(q)[ss], axis=1)
        label = "as planned" if iteration == 0 else f"corrected x {iteration}"
        rows.append((label, *np.percentile(err, [50, 90]), np.mean(err < 0.02)))
        if iteration in (0, 3):
            played[label] = ([play_in_mujoco(ch, plan, q[0], r) for r in (1.0, 0.3, 0.1)]
                             + [play_in_mujoco(ch, plan, q[0], None, c) for c in ("servos", "warpanim")]
                             + play_in_warpanim(ch, [plan], [q[0]]))
        if iteration < 3:
            plan.correct(plan.zmp_error(q))
    lines = ["| CoM plan | full-body ZMP off the plan in single support: median / 90th percentile (cm) | within 2 cm "
             "| MuJoCo, its contacts at damping ratio 1 / 0.3 / 0.1, servos | MuJoCo, warpanim's contact, servos "
             "| MuJoCo, warpanim's contact and tracking | warpanim |", "|---|---|---|---|---|---|---|"]
    for label, p50, p90, near in rows:
        runs = played.get(label, [""] * 6)
        lines.append(f"| {label} | {100 * p50:.1f} / {100 * p90:.1f} | {100 * near:.0f} % | {' / '.join(runs[:3])} "
                     f"| {runs[3]} | {runs[4]} | {runs[5]} |")
    lines += ["", f"Wall time: {time.perf_counter() - t_wall:.0f} s."]
    report("walk plan", "CPU (numpy, MuJoCo)", "walk_plan.py", argv,
           f"A point-mass walking plan for the built-in humanoid (stride {args.stride:g} m per two steps, "
           f"{args.step:g} s per step, {args.steps} steps), its full-body ZMP and its open-loop playback in MuJoCo and in warpanim "
           "(docstring).", lines, not args.no_results)


if __name__ == "__main__":
    main()
