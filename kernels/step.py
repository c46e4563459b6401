"""The simulation step (DESIGN.md, "One simulation step"), fused into one kernel, one thread per instance.

Per step, for the state at time t (whose kinematics, contact forces and support points the
previous step, or ``sense_kernel`` after a state change, left in Data and State):
7a. the initial conditions of the movements that start now;
1. ideal: the acceleration commanded by the last re-interpolation (``qdd_cmd``);
2. the external pushes of this time, added to the contact forces;
3. hybrid inverse dynamics: joint accelerations qdd_cmd, free root unactuated, against the
   external forces the movements expect -> needed forces. Expected are the pushes and the
   contact forces, less those on support points that a running movement lifts (its ``swing``
   groups: a step's swing foot, until its final condition holds). Contact on a lifted point is
   a disturbance that the ground wins: a trailing toe that scuffs the ground at lift-off is
   deflected instead of being driven through it by the muscles, which lifted the whole body
   when inverse dynamics compensated the scuff;
4. muscle pairs: real forces from the needed ones, strains updated;
5. forward dynamics with the real forces and the external forces, the muscles' force-velocity
   damping made implicit ((M + dt D) qdd, D = -d tau / d qd), and the contact's normal damping
   where the scene asks for it (ContactParams.implicit_damping); semi-implicit Euler;
2'. kinematics, support points and contact forces of the new state (for conditions and the next step);
6. re-interpolation: the next step's qdd_cmd from the actual p, p', the actual p'' filtered
   over 50 ms (see below) and the ideal at t + H, held within the joint's range (a key past it
   asks for the range's end at rest: pressed against the passive tissue at the limit, the
   muscles stored a command that snapped the joint back when the load left it, as a trailing
   foot's ankle did at toe-off, kicking the body off the ground);
7. intermediate and final conditions of the running movements, on the new state, latched;
8. recording of q into the output frame, where this step ends on one;
and, if the simulation tracks them, the outcomes of the take (kernels/outcomes.py): muscle use
and work, centre-of-mass statistics.

Re-interpolation starts from the actual p'' low-pass filtered with a 50 ms time constant (the
p'' this step commanded, moved toward the actual one by dt / 50 ms), a refinement of
DESIGN.md's "actual p''". The two are equal whenever the muscles delivered the needed forces
and no lifted support point touches (steps 3 and 5 then use the same external forces); they
differ where the muscles fell short (strength, StrainSpd, or the active muscle changing sign)
and where the ground deflects a lifted point. Starting from the actual
p'' carries each shortfall into the next command, and under contact the shortfalls come back
every few steps; the filter passes sustained ones (a saturated joint's command does not wind
up) and not those of single steps. Measured on the humanoid standing with the library's
``stand``, 128 instances, joints perturbed by N(0, sigma) and set down on the ground (CPU,
6 s): upright 74 % (sigma 0.01 rad) and 61 % (0.02 rad) from the actual p'', 96 % and 95 %
from the filtered one (99 % and 93 % from the commanded p'' unfiltered); the 1-DOF arm of
tests/test_simulation.py meets its keys within 0.0018 rad at 20 N m peak torque and misses
them by 0.047 rad from the actual p'' (equal within 1e-4 rad at 50 N m and above).

The muscles' force falls with their shortening speed (Hill's curve), a damping of up to
peak x strain x 15.6 / vmax (N m s/rad) on the lengthening side. On a light distal segment
(the foot about the ankle, about 0.005 kg m^2) that damping taken explicitly is unstable at dt = 1 ms:
a loaded ankle chattered step to step, and the asymmetric curve rectified the chatter into
torques several times the needed ones (tests/test_simulation.py, the loaded light link). Step 5
therefore adds dt x damping to M's diagonal, as MuJoCo's implicit damping does.

Instances are independent: a failed one (non-finite or runaway state: status 1; a failed
condition: status 2) is frozen at its last state and flagged, and no other instance reads
anything of it.
"""

import warp as wp

from .conditions import Programs, Slots, check_conditions
from .contact import Contact, contact_forces
from .dynamics import FREE, Data, Model, accelerations, com_velocity, hybrid, kinematics
from .integrate import integrate
from .muscles import Muscles, muscle_pair, strain_rate
from .outcomes import outcomes_com, outcomes_muscles, outcomes_start
from .splines import reinterp_acc, spline_eval

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

RUNAWAY_SPEED = wp.constant(200.0)  # rad/s or m/s: no character moves a DOF this fast unless it blew up
ACC_TAU = wp.constant(0.05)  # s: the re-fit's p'' follows the actual one with this time constant


@wp.struct
class State:
    """What a step changes, per instance (leading axis N). Units: SI, rad."""

    q: wp.array2d(dtype=float)  # [N, nq]
    qd: wp.array2d(dtype=float)  # [N, nv]
    qdd: wp.array2d(dtype=float)  # [N, nv] actual accelerations of the last step
    qdd_cmd: wp.array2d(dtype=float)  # [N, nv] acceleration commanded for the next step
    need: wp.array2d(dtype=float)  # [N, nv] forces inverse dynamics asked of the muscles
    tau: wp.array2d(dtype=float)  # [N, nv] forces the muscles applied
    damp: wp.array2d(dtype=float)  # [N, nv] their damping -d tau / d qd (force-velocity), integrated implicitly
    strain: wp.array3d(dtype=float)  # [N, nv, 2] positive / negative muscle, in [0, 1]
    nstep: wp.array(dtype=int)  # [N] steps taken
    t: wp.array(dtype=float)  # [N] simulated time, s: nstep dt
    status: wp.array(dtype=int)  # [N] 0 running, 1 failed (non-finite or runaway state), 2 stopped by a condition
    support: wp.array2d(dtype=int)  # [N, nsp] 1 where a support point touches
    anchor: wp.array2d(dtype=wp.vec3)  # [N, nsp] stiction anchors, world, m
    xfrc: wp.array3d(dtype=float)  # [N, nbody, 6] external forces of the step (contact + push)
    xfrc_id: wp.array3d(dtype=float)  # [N, nbody, 6] those the inverse dynamics expects (step 3)
    fsp: wp.array3d(dtype=float)  # [N, nsp, 6] contact force and torque (about the body's CoM) per support point
    cdamp: wp.array3d(dtype=float)  # [N, nsp, 7] each point's normal contact damping (kernels/contact.py), made implicit
    seg_t: wp.array3d(dtype=float)  # [N, nv, S] spline segment start times, s
    seg_c: wp.array3d(dtype=wp.vec4)  # [N, nv, S] segment coefficients
    seg_n: wp.array2d(dtype=int)  # [N, nv] number of segments; -1: limp (muscles off, no ideal)
    hold: wp.array2d(dtype=float)  # [N, nv] value held outside the segments (last key)
    end_t: wp.array2d(dtype=float)  # [N, nv] time of the last key, s
    push_body: wp.array2d(dtype=int)  # [N, P] body (world excluded) of each push, -1 none
    push_force: wp.array2d(dtype=wp.vec3)  # [N, P] N, world, at the body's CoM
    push_start: wp.array2d(dtype=float)  # [N, P] s
    push_end: wp.array2d(dtype=float)  # [N, P] s
    outcomes: wp.array2d(dtype=float)  # [N, NOUT] accumulated since set_state (kernels/outcomes.py); [0, NOUT]: off


@wp.func
def record(st: State, i: int, frames: wp.array3d(dtype=float), slot: int):
    """q of instance i into output frame ``slot`` of frames [F, N, nq] (-1: not a frame step)."""
    if slot >= 0:
        for k in range(st.q.shape[1]):
            frames[slot, i, k] = st.q[i, k]


@wp.func
def sense(m: Model, c: Contact, st: State, d: Data, i: int):
    """Kinematics, body velocities, support points and contact forces of the current state."""
    kinematics(m, d, i, st.q)
    com_velocity(m, d, i, st.qd)
    for b in range(m.nbody - 1):
        for k in range(6):
            st.xfrc[i, b, k] = 0.0
    contact_forces(m, c, d, i, st.support, st.anchor, st.xfrc, st.fsp, st.cdamp)


@wp.kernel
def sense_kernel(m: Model, c: Contact, st: State, d: Data):
    """What a step expects to find for the current state, and a new take of the outcomes; after set_state."""
    i = wp.tid()
    sense(m, c, st, d, i)
    if st.outcomes.shape[0] > 0:
        outcomes_start(m, d, i, st.outcomes)


@wp.func
def expected_forces(sl: Slots, m: Model, st: State, i: int):
    """st.xfrc_id of instance i: st.xfrc less the contact on the support points that a running
    movement (its final condition not yet held) lifts."""
    for b in range(st.xfrc.shape[1]):
        for k in range(6):
            st.xfrc_id[i, b, k] = st.xfrc[i, b, k]
    for s in range(m.nsp):
        lifted = int(0)
        for slot in range(sl.node.shape[1]):
            n = sl.node[i, slot]
            if n >= 0 and sl.latch[i, slot] == 0 and sl.lift[i, slot, s] != 0:
                lifted = 1
        if lifted != 0:
            b = m.sp_body[s] - 1
            for k in range(6):
                st.xfrc_id[i, b, k] = st.xfrc_id[i, b, k] - st.fsp[i, s, k]


@wp.func
def conditions(pr: Programs, sl: Slots, m: Model, st: State, i: int, which: int):
    return check_conditions(pr, sl, m, i, which, st.nstep[i], st.t[i], st.q, st.support, st.seg_t, st.seg_c,
                            st.seg_n, st.hold, st.end_t)


@wp.kernel
def step_kernel(m: Model, mu: Muscles, c: Contact, st: State, d: Data, pr: Programs, sl: Slots, dt: float,
                preview: float, frames: wp.array3d(dtype=float), slot: int, first: int):
    i = wp.tid() + first  # a launch steps instances first ... first + dim - 1
    if st.status[i] != 0:
        record(st, i, frames, slot)
        return
    t = st.t[i]
    # 7a. movements that start now must meet their initial conditions
    if conditions(pr, sl, m, st, i, 0) == 0:
        st.status[i] = 2
        record(st, i, frames, slot)
        return
    # 2. the pushes of this time, on top of the contact forces of this state
    for s in range(st.push_body.shape[1]):
        pb = st.push_body[i, s]
        if pb >= 0 and t >= st.push_start[i, s] and t < st.push_end[i, s]:
            f = st.push_force[i, s]
            for k in range(3):
                st.xfrc[i, pb, k] = st.xfrc[i, pb, k] + f[k]
    # 3. hybrid inverse dynamics with the commanded accelerations against the expected external
    # forces (also the composite inertias, which step 5 reuses: the configuration does not change
    # in between)
    expected_forces(sl, m, st, i)
    hybrid(m, d, i, st.q, st.qd, st.qdd_cmd, st.xfrc_id, 1, st.need)
    # 4. muscles
    v = i % m.nvariant
    rate = float(0.0)  # the fastest strain change of this step, share of its limit (for the outcomes)
    for k in range(m.nv):
        j = m.dof_jnt[k]
        if m.jnt_type[j] == FREE:
            st.tau[i, k] = 0.0
            st.damp[i, k] = 0.0
        else:
            p = st.q[i, m.jnt_qposadr[j]]
            limp = int(0)
            if st.seg_n[i, k] < 0:
                limp = 1
            s0 = st.strain[i, k, 0]
            s1 = st.strain[i, k, 1]
            st.tau[i, k] = muscle_pair(mu, i, v, k, st.need[i, k], p, st.qd[i, k], st.strain, dt, limp, st.damp)
            if st.outcomes.shape[0] > 0:
                rate = wp.max(rate, wp.max(strain_rate(mu, k, s0, st.strain[i, k, 0], dt),
                                           strain_rate(mu, k, s1, st.strain[i, k, 1], dt)))
    # 5. forward dynamics and integration, unless the state runs away
    accelerations(m, d, i, st.q, st.qd, st.tau, 1, st.xfrc, 1, st.qdd, st.damp, dt, st.cdamp, c.implicit)
    ok = int(1)
    for k in range(m.nv):
        w = st.qd[i, k] + dt * st.qdd[i, k]
        if not wp.isfinite(w) or wp.abs(w) > RUNAWAY_SPEED:
            ok = 0
    if ok == 0:
        st.status[i] = 1
        record(st, i, frames, slot)
        return
    if st.outcomes.shape[0] > 0:
        outcomes_muscles(m, i, st.qd, st.tau, st.strain, rate, dt, st.outcomes)
    integrate(m, i, st.q, st.qd, st.qdd, dt)
    n = st.nstep[i] + 1
    st.nstep[i] = n
    t = float(n) * dt
    st.t[i] = t
    # 2'. the new state's kinematics and contacts
    sense(m, c, st, d, i)
    if st.outcomes.shape[0] > 0:
        outcomes_com(m, d, i, st.outcomes)
    # 6. re-interpolation toward the ideal state at t + H, from this step's commanded p'' moved
    # toward the actual one
    for k in range(m.nv):
        j = m.dof_jnt[k]
        if m.jnt_type[j] == FREE:
            continue
        if st.seg_n[i, k] < 0:  # limp: the command follows the motion
            st.qdd_cmd[i, k] = st.qdd[i, k]
            continue
        ideal = spline_eval(st.seg_t, st.seg_c, st.seg_n, st.hold, st.end_t, i, k, t + preview)
        if ideal[0] > mu.upper[k]:  # a key past the joint's range: its end, at rest
            ideal = wp.vec3(mu.upper[k], 0.0, 0.0)
        elif ideal[0] < mu.lower[k]:
            ideal = wp.vec3(mu.lower[k], 0.0, 0.0)
        seed = st.qdd_cmd[i, k] + wp.min(dt / ACC_TAU, 1.0) * (st.qdd[i, k] - st.qdd_cmd[i, k])
        st.qdd_cmd[i, k] = reinterp_acc(st.q[i, m.jnt_qposadr[j]], st.qd[i, k], seed, ideal, preview, dt)
    # 7. conditions of the running movements on the new state
    if conditions(pr, sl, m, st, i, 1) == 0:
        st.status[i] = 2
    # 8. record
    record(st, i, frames, slot)


@wp.kernel
def relax_kernel(st: State, rows: wp.array(dtype=int), dofs: wp.array(dtype=int), qadr: wp.array(dtype=int)):
    """DOFs dofs [D] of instances rows [n] go limp (muscles off, no ideal), holding their
    position now (q at qpos address qadr [D]) as the value a condition on their ideal sees.
    Launched over [n, D]."""
    r, c = wp.tid()
    i = rows[r]
    k = dofs[c]
    st.seg_n[i, k] = -1
    st.hold[i, k] = st.q[i, qadr[c]]
    st.end_t[i, k] = st.t[i]


@wp.kernel
def gather_state_kernel(st: State, rows: wp.array(dtype=int), out: wp.array2d(dtype=float)):
    """out [n, nq + nv + nsp + 1]: q, qd, support (0 / 1) and time of the given instances."""
    r = wp.tid()
    i = rows[r]
    nq = st.q.shape[1]
    nv = st.qd.shape[1]
    nsp = st.support.shape[1]
    for k in range(nq):
        out[r, k] = st.q[i, k]
    for k in range(nv):
        out[r, nq + k] = st.qd[i, k]
    for k in range(nsp):
        out[r, nq + nv + k] = float(st.support[i, k])
    out[r, nq + nv + nsp] = st.t[i]
