"""The library jump's keys (motions/jump.py, ``Jump.keys``) on the simulation's device: the
knees' bend over the jump's phases (crouch, hold, push, flight, landing; its times at body
scale 1, run on a clock slowed by a factor per instance), the touch-down found
from the contacts, the legs posed as the stand's are (kernels/stand.py: ``balanced_pelvis``,
``stance_leg``) for the hips that bend makes, the feet in the air sent below the capture point,
the trunk leaning with the knees; written as Simulation.upload_keys packs keys, for the spline
fit on the device.

Angles in rad, lengths in m, times in s; world axes, Z up. Legs: 0 left, 1 right.
"""

import warp as wp

from .legs import yaw
from .stand import balanced_pelvis, put_key, put_leg, stance_leg

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

NEVER = wp.constant(1.0e30)  # s: a touch-down not yet seen
G = wp.constant(9.81)  # m/s^2


@wp.struct
class JumpLaws:
    """The jump's constants (motions/jump.py)."""

    lean: float  # rad of spine_flex per rad of the knees' bend
    air: float  # rad: the knees' bend in flight
    absorb: float  # s from touch-down to the landing's deepest point
    recover: float  # s from there back to standing
    balance_at: wp.vec3  # m in the foot's frame at scale 1: the point the CoM is kept over
    mid_foot: wp.vec3  # m in the foot's frame at scale 1: the middle of the sole
    reach: float  # of l1 + l2: the farthest an ankle is put from its hip


@wp.func
def smooth(u: float):
    u = wp.clamp(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


@wp.func
def flying(u: float, p: wp.array2d(dtype=float), i: int, down: float):
    """Whether instance i is in the air at u s since the jump began: after its planned take-off
    (p [n, 6]: depth, crouch, hold, push, land, ...), before its touch-down ``down`` (s, NEVER
    before it is seen); times on the jump's clock (kernel's docstring)."""
    return u >= p[i, 1] + p[i, 2] + p[i, 3] and u < down


@wp.func
def knee_bend(u: float, p: wp.array2d(dtype=float), i: int, down: float, laws: JumpLaws):
    """The knees' bend (rad) at u s since the jump began, for instance i's parameters p [n, 6]
    (depth, crouch, hold, push, land, ...) and touch-down ``down`` (s, NEVER before it is seen);
    times on the jump's clock."""
    depth, crouch, hold, push, land = p[i, 0], p[i, 1], p[i, 2], p[i, 3], p[i, 4]
    start = crouch + hold
    bend = depth * smooth(u / crouch)  # crouch, then hold
    if u >= start:
        bend = depth * wp.cos(0.5 * wp.pi * wp.clamp((u - start) / push, 0.0, 1.0))  # push: fastest at take-off
    if flying(u, p, i, down):
        bend = laws.air * smooth((u - start - push) / 0.1)
    since = u - down
    if since >= 0.0:
        if since < laws.absorb:
            bend = laws.air + (land - laws.air) * smooth(since / laws.absorb)
        else:
            bend = land * (1.0 - smooth((since - laws.absorb) / laws.recover))
    return bend


@wp.kernel
def jump_keys_kernel(state: wp.array2d(dtype=float), nq: int, feet: wp.array(dtype=int), x: wp.array3d(dtype=float),
                     com: wp.array2d(dtype=float), body: wp.array(dtype=int), legs: wp.array2d(dtype=float),
                     p: wp.array2d(dtype=float), gains: wp.array2d(dtype=float), t: wp.array(dtype=float),
                     rows: wp.array(dtype=int), left: wp.array(dtype=int), down: wp.array(dtype=float),
                     leads: wp.array(dtype=float), laws: JumpLaws, keys: wp.array3d(dtype=float)):
    """Launched over n instances. Inputs: state [n, >= nq + nv + nsp] their q, qd and support
    (MovementState.on_device: qd's first two columns the root's horizontal velocity, m/s; a
    support point's column 1 where it touches); feet the support columns of the feet (state's);
    x [n, nbody, 7] the bodies' world poses (position, quaternion wxyz) and com [n, 6] the CoM
    and its velocity, as wa.dynamics.body_motion_on_device gives them; body [3] the pelvis',
    left and right foot's numbers in x; legs [n, 4] each instance's body scale, thigh and shin
    lengths and the hip joints' distance from the pelvis' sagittal plane (m); p [n, 6] the
    jump's depth, crouch, hold, push, land (its times at body scale 1) and the factor ts its
    times are stretched by; gains [n, 3] kp, kd and land_kd (s); t [n] s since the jump began;
    rows [n] the instances' numbers, whose records ``left`` (both feet have left the ground: 1)
    and ``down`` (s: the touch-down) are kept from tick to tick and set at t = 0; leads [K] s,
    the keys' times ahead. Output: keys [n, 12, 2 K], per DOF (hip_flex, hip_abd, knee_flex,
    ankle_flex, ankle_inv of the left leg, then the right's, then spine_flex and spine_bend)
    the K key times, then their values (motions/jump.py has the law)."""
    i = wp.tid()
    R, now = rows[i], t[i]
    if now == 0.0:
        left[R] = 0
        down[R] = NEVER
    ts = p[i, 5]  # the jump's times are at body scale 1: its law runs on the clock now / ts
    start, off = p[i, 1] + p[i, 2], p[i, 1] + p[i, 2] + p[i, 3]
    touching = int(0)
    for k in range(feet.shape[0]):
        if state[i, feet[k]] > 0.5:
            touching = 1
    if now / ts > start and touching == 0:
        left[R] = 1
    if down[R] == NEVER and ((left[R] == 1 and touching == 1) or (left[R] == 0 and now / ts >= off + 0.1)):
        down[R] = now
    s, l1, l2 = legs[i, 0], legs[i, 1], legs[i, 2]
    # the balance damps the root's velocity by kd, from the touch-down on the CoM's by land_kd (motions/jump.py)
    v = wp.vec2(state[i, nq], state[i, nq + 1])
    kd = gains[i, 1]
    if now >= down[R]:
        v = wp.vec2(com[i, 3], com[i, 4])
        kd = gains[i, 2]
    pelvis = balanced_pelvis(x, com, i, body, laws.balance_at * s, 0.0, v, gains[i, 0], kd)
    h = yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6])
    fwd, side = wp.vec2(wp.cos(h), wp.sin(h)), wp.vec2(-wp.sin(h), wp.cos(h))
    # off the ground, or flying at any key: the feet below the capture point, hip width apart
    placed = touching == 0
    for k in range(leads.shape[0]):
        if flying((now + leads[k]) / ts, p, i, down[R] / ts):
            placed = True
    fl = body[1]
    lift = wp.max(com[i, 2] - x[i, fl, 2], 0.1)
    capture = wp.vec2(com[i, 0], com[i, 1]) + wp.vec2(state[i, nq], state[i, nq + 1]) * wp.sqrt(lift / G)
    mid = capture - laws.mid_foot[0] * s * fwd  # the ankles' middle
    for k in range(leads.shape[0]):
        bend = knee_bend((now + leads[k]) / ts, p, i, down[R] / ts, laws)
        depth = wp.min(wp.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * wp.cos(bend)), laws.reach * (l1 + l2))
        for j in range(2):
            b = body[1 + j]
            foot = wp.vec2(x[i, b, 0], x[i, b, 1])
            if placed:
                foot = mid + (1.0 - 2.0 * float(j)) * legs[i, 3] * side
            put_leg(keys, i, j, k, leads[k], stance_leg(foot, pelvis, h, 0.0, legs, i, j, depth, laws.reach))
        put_key(keys, i, 10, k, leads[k], laws.lean * bend)
        put_key(keys, i, 11, k, leads[k], 0.0)
