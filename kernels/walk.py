"""The library walk's per-tick work (motions/walk.py, ``Walk.keys``) on the simulation's device:
``walk_tick_kernel`` over instances (the walk's clock, the swing, the velocity error, the
pelvis' roll and heading: what each instance needs this tick, from the state, its walker
record and the plan), then ``walk_keys_kernel`` over instances and key times (the plan's poses
with the walk's corrections: lateral balance, fore-aft balance before the first step, the
stance hip giving way to the roll, heading, the swing leg in the world and its held
correction, arm swing), written as Simulation.upload_keys packs keys, for the spline fit on
the device.

Angles in rad, lengths in m, times in s. Plan tables (``WalkPlans``, for P plans on a grid of
``dt`` s, G points): the plan's poses Q [P, G, C] of the walk's C = len(walk.DOFS) planned
DOFs; ankle [P, G, 2, 4] the planned ankles (X, Y, Z from the hip of an upright pelvis, and the
height above the ground); the CoM's sideways velocity vy [P, G] (m/s), forward progress cx
[P, G] (m) and sideways place from the right ankle's place at the start shift [P, G] (m, what
the weight shift before the first step follows); and per plan its start t0, step time T, single support Tss (s), steps N, grid
points glen, half (a step's length) and foot0 (the feet's middle ahead of the CoM at the
start), all at body scale 1. Per instance (``Walkers``, by instance number R: the scheduler's
rows) what the walk's start fixed and what its ticks change. Legs: 0 left, 1 right.
"""

import warp as wp

from .jump import smooth
from .legs import swing_leg_correction, vec5, yaw

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

CYCLE, TAIL = 4, 4  # a long walk repeats the plan's steps CYCLE and CYCLE + 1 until its last TAIL (motions/walk.py)


@wp.struct
class WalkPlans:
    """The plans' tables (module docstring), on the device."""

    Q: wp.array3d(dtype=float)  # [P, G, C] rad or m
    ankle: wp.array4d(dtype=float)  # [P, G, 2, 4] m
    vy: wp.array2d(dtype=float)  # [P, G] m/s
    cx: wp.array2d(dtype=float)  # [P, G] m
    shift: wp.array2d(dtype=float)  # [P, G] m
    t0: wp.array(dtype=float)  # [P] s
    T: wp.array(dtype=float)  # [P] s
    Tss: wp.array(dtype=float)  # [P] s
    half: wp.array(dtype=float)  # [P] m
    foot0: wp.array(dtype=float)  # [P] m
    N: wp.array(dtype=int)  # [P] steps
    glen: wp.array(dtype=int)  # [P] grid points
    dt: float  # s, the grid


@wp.struct
class Walkers:
    """Per instance R: set at the walk's start (plan to footing), then changed by its ticks
    (clock, ticked, footing, held)."""

    plan: wp.array(dtype=int)  # [R] plan number
    steps: wp.array(dtype=int)  # [R] steps to walk
    goal: wp.array(dtype=float)  # [R] rad: the heading to walk (the pelvis' at the start)
    origin: wp.array(dtype=wp.vec2)  # [R] m: the CoM at the start (world XY)
    scale: wp.array(dtype=float)  # [R] body scale
    l1: wp.array(dtype=float)  # [R] m: the thigh's length
    l2: wp.array(dtype=float)  # [R] m: the shin's length
    kd: wp.array(dtype=float)  # [R] s: the walk's parameters (motions/walk.py)
    kf: wp.array(dtype=float)  # [R] s
    recover: wp.array(dtype=float)  # [R] s
    sway: wp.array(dtype=float)  # [R]
    arms: wp.array(dtype=float)  # [R]
    clock: wp.array(dtype=float)  # [R] s: the walk's own clock
    ticked: wp.array(dtype=float)  # [R] s: the movement's time at the last tick
    footing: wp.array(dtype=float)  # [R] m at scale 1: the stance foot's lead on the plan's footfalls
    held: wp.array4d(dtype=float)  # [R, 2, K, 5] each leg's kept swing correction (rad)
    ease: wp.array2d(dtype=float)  # [R, C] rad: the pose at the start less the rest pose, eased out
    ease_s: wp.array(dtype=float)  # [R] s: over this time
    e0: wp.array(dtype=float)  # [R] m: the CoM's sideways place from the right foot at the start (walk frame)


@wp.struct
class WalkLaws:
    """The walk's constants (motions/walk.py)."""

    clock_tau: float  # s
    max_lag: float  # s
    max_lead: float  # s
    footing_tau: float  # s
    recover_from: float  # m/s
    cross_max: float  # m at scale 1
    heading_max: float  # rad
    swing_ramp: float  # share of the single support
    swing_hold: float  # s
    shift_kp: float  # over the weight shift: the pelvis moved by -shift_kp times the CoM's place error
    shift_kd: float  # s, and by -shift_kd times its sideways velocity error
    fore_kp: float  # over the weight shift: the pelvis moved back by fore_kp times the CoM's lead on the plan's
    fore_kd: float  # s, and by fore_kd times its forward velocity's
    abd_l: int  # qpos columns of the shoulders' abduction (state's second axis)
    abd_r: int
    foot_l: int  # body numbers (x's second axis)
    foot_r: int
    thigh_l: int
    thigh_r: int


@wp.struct
class WalkTick:
    """What ``walk_tick_kernel`` computes for each of the n instances of a tick, for the keys."""

    grid: wp.array2d(dtype=int)  # [n, K] plan grid point of each key
    swing: wp.array(dtype=int)  # [n] the swinging leg, -1 none
    walking: wp.array(dtype=int)  # [n] 1 once the steps have begun
    u: wp.array(dtype=float)  # [n] share of the single support gone
    lean: wp.array(dtype=float)  # [n] rad: the stance legs' hip_abd and ankle_inv turned by -lean (left), +lean (right)
    fore: wp.array(dtype=float)  # [n] rad: before the first step, hip_flex turned by +fore, ankle_flex by -fore
    roll: wp.array(dtype=float)  # [n] rad: the pelvis' roll (left side up)
    roll_rate: wp.array(dtype=float)  # [n] rad/s
    land: wp.array(dtype=float)  # [n] rad: the swing hip_rot's turn at the touch-down
    turn: wp.array2d(dtype=float)  # [n, 2] rad: each stance hip_rot's turn
    pelvis: wp.array(dtype=wp.quat)  # [n] the pelvis' orientation (Warp xyzw)
    hip_z: wp.array(dtype=float)  # [n] m: the swing leg's hip joint's height (world)
    place: wp.array(dtype=float)  # [n] m: the swing foot moved this far left (walk frame)
    ramp: wp.array(dtype=float)  # [n] share of the swing correction ramped in
    decay: wp.array(dtype=float)  # [n] the held correction's decay since the last tick
    arm: wp.array2d(dtype=float)  # [n, 2] share of each arm's swing: the cosine of its shoulder's abduction, 0 beyond 90 deg
    stay: wp.array3d(dtype=float)  # [n, K, 2] share of the stance's sideways start offset (its width part) still in
    # each leg's key: all of it until the leg's first swing, eased out (smoothstep) over that swing's single support


@wp.func
def plan_time(P: WalkPlans, r: int, steps: int, u: float):
    """The plan time (s) of plan r at walk time u (s since the start, at the plan's scale) of a
    walk of ``steps`` steps: steps past the plan's CYCLE repeat its two steps there; and how
    many steps the walk is ahead of the plan's poses there."""
    t0, T, N, S = P.t0[r], P.T[r], P.N[r], steps
    k = int(wp.floor((u - t0) / T))
    tau = u - t0 - float(k) * T
    pk = k
    if S > N and k >= CYCLE + 2 and k < S - TAIL:
        pk = CYCLE + k % 2
    elif k >= S - TAIL:
        pk = k - (S - N)
    if k < 0:
        return u, 0
    if k >= S:
        return t0 + float(N) * T + (u - t0 - float(S) * T), S - N
    return t0 + float(pk) * T + tau, k - pk


@wp.func
def swing_at(P: WalkPlans, r: int, t: float):
    """At plan time t of plan r: the swing foot (0 left, 1 right, -1 none), the share of the
    single support gone, and the plan's step under way (-1 before the first)."""
    k = int(wp.floor((t - P.t0[r]) / P.T[r]))
    tau = t - P.t0[r] - float(k) * P.T[r]
    swing = int(-1)
    if k >= 0 and k < P.N[r] and tau < P.Tss[r]:
        swing = k % 2
    return swing, wp.clamp(tau / P.Tss[r], 0.0, 1.0), k


@wp.func
def grid_point(P: WalkPlans, r: int, t: float):
    return wp.clamp(int(wp.round(t / P.dt)), 0, P.glen[r] - 1)


@wp.func
def wrap(a: float):
    return wp.atan2(wp.sin(a), wp.cos(a))


@wp.kernel
def start_walkers_kernel(rows: wp.array(dtype=int), plan: wp.array(dtype=int), steps: wp.array(dtype=int),
                         real: wp.array2d(dtype=float), state: wp.array2d(dtype=float), qcols: wp.array(dtype=int),
                         rest: wp.array2d(dtype=float), w: Walkers):
    """Launched over the n instances that start walking: their records (rows [n] their numbers),
    from plan [n], steps [n] and real [n, 13] (goal, origin X, Y, scale, l1, l2, kd, kf,
    recover, sway, arms, ease, e0); the clock, footing and held correction at 0; w.ease, their pose
    at the start (state [n, >= nq]: q's columns; qcols [C] those of the plan's DOFs) less the
    pose each one's plan is eased from (rest [n, C], rad: the rest pose, and the lean of a plan
    that starts with the CoM ahead of the rest pose's, GaitPlans.lean)."""
    i = wp.tid()
    R = rows[i]
    for c in range(rest.shape[1]):
        w.ease[R, c] = state[i, qcols[c]] - rest[i, c]
    w.plan[R] = plan[i]
    w.steps[R] = steps[i]
    w.goal[R] = real[i, 0]
    w.origin[R] = wp.vec2(real[i, 1], real[i, 2])
    w.scale[R] = real[i, 3]
    w.l1[R] = real[i, 4]
    w.l2[R] = real[i, 5]
    w.kd[R] = real[i, 6]
    w.kf[R] = real[i, 7]
    w.recover[R] = real[i, 8]
    w.sway[R] = real[i, 9]
    w.arms[R] = real[i, 10]
    w.ease_s[R] = real[i, 11]
    w.e0[R] = real[i, 12]
    w.clock[R] = 0.0
    w.ticked[R] = 0.0
    w.footing[R] = 0.0
    for j in range(2):
        for k in range(w.held.shape[2]):
            for c in range(5):
                w.held[R, j, k, c] = 0.0


@wp.kernel
def walk_tick_kernel(P: WalkPlans, w: Walkers, laws: WalkLaws, rows: wp.array(dtype=int), t: wp.array(dtype=float),
                     state: wp.array2d(dtype=float), nq: int, x: wp.array3d(dtype=float), com: wp.array2d(dtype=float),
                     leads: wp.array(dtype=float), tick: WalkTick):
    """Launched over the n instances of a tick. Inputs: rows [n] their numbers (w's records); t
    [n] s since their walk started; state [n, >= nq + nv] their q, then qd (MuJoCo's layout);
    x [n, nbody, 7] the bodies' world poses (position, quaternion wxyz) and com [n, 6] the CoM
    and its velocity (m, m/s, world), as wa.dynamics.body_motion_on_device gives them; leads [K] s, the
    keys' times ahead. Outputs: tick; w's clock, ticked and footing advanced (motions/walk.py,
    Walk: the clock runs at 1 - lag / clock_tau, within 0.5 to 1.5, lag from the CoM's progress
    along the heading against the plan's at the clock, less the stance foot's lead on the plan's
    footfalls followed over the single supports at 1 / footing_tau per s; never more than
    max_lead ahead of t nor max_lag behind, and at twice the rate after the last step). Before
    the first step, tick.fore from the CoM's lead on the plan's CoM (at the clock) along the
    heading and that velocity's. tick.arm from the shoulders' abduction in state."""
    i = wp.tid()
    R = rows[i]
    r, steps, s, goal = w.plan[R], w.steps[R], w.scale[R], w.goal[R]
    ts = wp.sqrt(s)  # the plan's time scale
    now, ticked = t[i], w.ticked[R]
    dt = now - ticked
    origin = w.origin[R]
    fwd = wp.vec2(wp.cos(goal), wp.sin(goal))
    side = wp.vec2(-wp.sin(goal), wp.cos(goal))  # the walk frame's left
    c = wp.vec2(com[i, 0], com[i, 1])
    # the clock
    pt, repeated = plan_time(P, r, steps, w.clock[R] / ts)
    planned = P.cx[r, grid_point(P, r, pt)] + float(repeated) * P.half[r]  # m at scale 1
    walked = wp.dot(c - origin, fwd) / s
    swing, u, k = swing_at(P, r, pt)
    foot = laws.foot_r  # the stance foot (the right one in double support)
    if swing == 1:
        foot = laws.foot_l
    stance = wp.vec2(x[i, foot, 0], x[i, foot, 1])
    footing = w.footing[R]
    error = wp.dot(stance - origin, fwd) / s - (P.foot0[r] + float(k + repeated) * P.half[r]) - footing
    if swing >= 0:
        footing += wp.min(dt / laws.footing_tau, 1.0) * error
    lag = (planned - walked + footing) * P.T[r] / P.half[r]  # s at scale 1
    rate = wp.clamp(1.0 - lag / laws.clock_tau, 0.5, 1.5)
    if pt >= P.t0[r] + float(P.N[r]) * P.T[r]:
        rate = 2.0
    clock = wp.clamp(w.clock[R] + dt * rate, now - laws.max_lag, now + laws.max_lead)
    w.clock[R] = clock
    w.ticked[R] = now
    w.footing[R] = footing
    # the plan now and at the keys
    pt, repeated = plan_time(P, r, steps, clock / ts)
    for j in range(leads.shape[0]):
        pk, _ = plan_time(P, r, steps, (clock + leads[j]) / ts)
        tick.grid[i, j] = grid_point(P, r, pk)
        _, uk, kk = swing_at(P, r, pk)
        for leg in range(2):  # the left leg swings first (step 0), the right next (step 1): 1 before, 0 after
            tick.stay[i, j, leg] = 1.0 - smooth(uk + float(kk - leg))
    swing, u, k = swing_at(P, r, pt)
    walking = int(0)
    if k >= 0:
        walking = 1
    tick.swing[i] = swing
    tick.walking[i] = walking
    tick.u[i] = u
    # lateral balance and foot placement, from the CoM's sideways velocity off the plan's (m/s)
    g = grid_point(P, r, pt)
    sideways = wp.dot(wp.vec2(com[i, 3], com[i, 4]), side)
    drift = sideways - ts * P.vy[r, g]
    lean = w.kd[R] * drift
    if k < 0:  # the weight shift before the first step: the CoM's place from the right foot, against the plan's
        right = wp.vec2(x[i, laws.foot_r, 0], x[i, laws.foot_r, 1])
        # the plan's shift, made to start where this walker's CoM started (so that a narrower or
        # wider stance than the plan's glides to the plan's end of the shift, not from it)
        end = s * P.shift[r, grid_point(P, r, P.t0[r])]
        ratio = wp.clamp((w.e0[R] - end) / (s * P.shift[r, 0] - end), 0.25, 4.0)
        drift = sideways - ratio * ts * P.vy[r, g]
        lean = laws.shift_kp * (wp.dot(c - right, side) - end - ratio * (s * P.shift[r, g] - end)) + laws.shift_kd * drift
    tick.lean[i] = -lean / (w.l1[R] + w.l2[R])
    fore = float(0.0)
    if k < 0:  # the CoM's place and velocity along the heading against the plan's, before the first step
        gn, gp = wp.min(g + 1, P.glen[r] - 1), wp.max(g - 1, 0)
        ahead = wp.dot(c - origin, fwd) - s * P.cx[r, g]
        span = float(gn - gp) * P.dt  # s at scale 1
        faster = wp.dot(wp.vec2(com[i, 3], com[i, 4]), fwd) - ts * (P.cx[r, gn] - P.cx[r, gp]) / span
        fore = laws.fore_kp * ahead + laws.fore_kd * faster
    tick.fore[i] = fore / (w.l1[R] + w.l2[R])
    beyond = wp.sign(drift) * wp.max(wp.abs(drift) - laws.recover_from, 0.0)
    place = (w.kf[R] * drift + w.recover[R] * beyond) * u
    outward = float(-1.0)  # the swing foot's outward side, along ``side``
    if swing == 0:
        outward = 1.0
    tick.place[i] = outward * wp.max(outward * place, -laws.cross_max * s * u)
    # the pelvis' roll (left side up) and its rate; its orientation; the heading terms
    pelvis = wp.quat(state[i, 4], state[i, 5], state[i, 6], state[i, 3])
    e = wp.quat_rotate(pelvis, wp.vec3(0.0, 1.0, 0.0))  # the pelvis' left, in the world
    av = wp.quat_rotate(pelvis, wp.vec3(state[i, nq + 3], state[i, nq + 4], state[i, nq + 5]))
    roll = wp.asin(wp.clamp(e[2], -1.0, 1.0))
    tick.roll[i] = roll
    tick.roll_rate[i] = (av[0] * e[1] - av[1] * e[0]) / wp.max(wp.cos(roll), 0.1)
    tick.pelvis[i] = pelvis
    hm = laws.heading_max
    tick.land[i] = wp.clamp(wrap(yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6]) - goal), -hm, hm)
    for j in range(2):
        f = laws.foot_l
        if j == 1:
            f = laws.foot_r
        tick.turn[i, j] = wp.clamp(wrap(goal - yaw(x[i, f, 3], x[i, f, 4], x[i, f, 5], x[i, f, 6])), -hm, hm)
    hip = laws.thigh_l
    if swing == 1:
        hip = laws.thigh_r
    tick.hip_z[i] = x[i, hip, 2]
    tick.ramp[i] = wp.min(u / laws.swing_ramp, 1.0)
    tick.decay[i] = wp.exp(-dt / laws.swing_hold)
    tick.arm[i, 0] = wp.max(wp.cos(state[i, laws.abd_l]), 0.0)
    tick.arm[i, 1] = wp.max(wp.cos(state[i, laws.abd_r]), 0.0)


@wp.kernel
def walk_keys_kernel(P: WalkPlans, w: Walkers, tick: WalkTick, rows: wp.array(dtype=int),
                     t: wp.array(dtype=float), leads: wp.array(dtype=float), cols: wp.array2d(dtype=int),
                     held_mask: wp.array(dtype=float), pitch_share: float, reach: float,
                     keys: wp.array3d(dtype=float)):
    """Launched over [n, K] (instance, key) after walk_tick_kernel. Inputs: the plans P, the
    walkers w (their records at rows [n]), tick; t [n] s since their walk started; leads [K] (s
    ahead of now, each key's time); cols [2, 6] each leg's columns in P.Q of its hip_flex,
    hip_abd, knee_flex, ankle_flex, ankle_inv (the swing correction's joints, in that order) and
    hip_rot; held_mask [5] which of those joints keep their correction after the swing;
    pitch_share, reach (of l1 + l2, the IK's farthest ankle). Before the first step both legs'
    hip_flex and ankle_flex turn by tick.fore (the pelvis moved back, the feet flat). The
    start's offset (w.ease) is added to the planned poses and eased out (smoothstep) over
    w.ease_s. Of the legs' hip_abd and ankle_inv, only the part that leans the legs (each leg's
    offset less the two legs' mean: the pelvis' place over the feet) is; the width part (the
    mean) is eased out over each leg's first swing instead (tick.stay), so that a stance
    narrower or wider than the plan's is not pushed to the plan's width with both feet down (the
    unloading foot slid, and its reaction threw the CoM toward the first stance foot). Outputs:
    keys [n, C + 2, 2 K], per DOF (the C planned ones, then the left and right shoulder_flex)
    the key times leads [K], then the values [K]; w.held, the correction each leg keeps (its
    held joints')."""
    i, k = wp.tid()
    R = rows[i]
    K = leads.shape[0]
    C = P.Q.shape[2]
    r = w.plan[R]
    g = tick.grid[i, k]
    u = wp.clamp((t[i] + leads[k]) / wp.max(w.ease_s[R], 1.0e-6), 0.0, 1.0)
    share = 1.0 - smooth(u)  # of the start's offset from the rest pose, still in the key
    for c in range(C):
        keys[i, c, k] = leads[k]
        keys[i, c, K + k] = P.Q[r, g, c] + share * w.ease[R, c]
    swing = tick.swing[i]
    walking = tick.walking[i]
    give = w.sway[R] * (tick.roll[i] + tick.roll_rate[i] * leads[k])  # the stance hip's, at this key's time
    for j in range(2):
        sign = 1.0 - 2.0 * float(j)
        stance = walking == 1 and swing != j  # both legs in double support
        keys[i, cols[j, 0], K + k] += tick.fore[i]
        keys[i, cols[j, 3], K + k] -= tick.fore[i]
        lean = float(0.0)
        if swing != j:  # a stance leg, or either before the first step
            lean = sign * tick.lean[i]
        abd = lean
        if swing == 1 - j:
            abd += sign * give
        keys[i, cols[j, 1], K + k] -= abd
        for c in range(1, 5, 3):  # hip_abd and ankle_inv: the width part of their start offset (the legs' mean)
            # eased out over the leg's first swing, the lean part (the rest) over ease as every other joint's
            keys[i, cols[j, c], K + k] += (tick.stay[i, k, j] - share) * 0.5 * (w.ease[R, cols[0, c]] + w.ease[R, cols[1, c]])
        keys[i, cols[j, 4], K + k] -= lean
        rot = float(0.0)
        if swing == j:
            rot = tick.land[i] * tick.u[i]
        elif stance:
            rot = tick.turn[i, j]
        keys[i, cols[j, 5], K + k] += sign * rot
        # the swing leg's correction; after its swing, that of its held joints, decaying
        s = w.scale[R]
        corr = vec5()
        if walking == 1:
            if swing == j:
                a = wp.vec4(P.ankle[r, g, j, 0] * s, P.ankle[r, g, j, 1] * s, P.ankle[r, g, j, 2] * s,
                            P.ankle[r, g, j, 3] * s)
                corr = tick.ramp[i] * swing_leg_correction(tick.pelvis[i], tick.roll[i], a, tick.hip_z[i],
                                                           tick.place[i], w.l1[R], w.l2[R], sign, pitch_share, reach)
            else:
                for c in range(5):
                    corr[c] = w.held[R, j, k, c] * tick.decay[i]
        for c in range(5):
            keys[i, cols[j, c], K + k] += corr[c]
            w.held[R, j, k, c] = corr[c] * held_mask[c]
    arm = 0.5 * w.arms[R] * (keys[i, cols[1, 0], K + k] - keys[i, cols[0, 0], K + k])
    for j in range(2):
        keys[i, C + j, k] = leads[k]
        keys[i, C + j, K + k] = (1.0 - 2.0 * float(j)) * tick.arm[i, j] * arm
