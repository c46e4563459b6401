"""The library's seat movements' keys (motions/seat.py: ``sit_down``, ``stand_up``) on the
simulation's device: the stand's balance law and leg pose (kernels/stand.py) for a squat down
onto a seat, and for a lean and a rise from it; written as Simulation.upload_keys packs keys,
for the spline fit on the device.

Both kernels are launched over n instances and share these inputs: state [n, >= nq + nv + nsp]
their q, then qd, then each support point's 1 where it touches (Simulation.rows_state's
layout); x [n, nbody, 7] the bodies' world poses (position, quaternion wxyz) and com [n, 6] the
CoM and its velocity, as wa.dynamics.body_motion_on_device gives them; body [3] the pelvis',
left and right foot's numbers in x; legs [n, 4] each instance's body scale, thigh and shin
lengths and the hip joints' distance from the pelvis' sagittal plane (m); t [n] s since the
movement began; rows [n] the instances' numbers, at which their records are kept; leads [K] s,
the keys' times ahead; mid_foot the middle of the sole in the foot's frame at scale 1 (m); reach
(of l1 + l2) the farthest an ankle is put from its hip. Output: keys [n, 16, 2 K], per DOF
(hip_flex, hip_abd, knee_flex, ankle_flex, ankle_inv of the left leg, then the right's, then
spine_flex, spine_bend, hip_rot_l, hip_rot_r, shoulder_flex_l, shoulder_flex_r) the K key
times, then their values.

At each key time the CoM should move to -(kp e + kd v) from its goal, e its horizontal offset
from there and v its velocity: the pelvis is sent that far times the balance's weight w (0: the
pelvis asked where it is), facing its heading, pitched, the ankles a given height below the
hips, where the feet are, level; spine_bend and the hips' rotations 0.

Angles in rad, lengths in m, times in s; world axes, Z up. Legs: 0 left, 1 right.
"""

import warp as wp

from .jump import smooth
from .legs import yaw
from .stand import balanced_pelvis, between_feet, put_key, put_leg, stance_leg

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

# sit_down, in m at body scale 1: the hips' height above the seat when seated (the thighs'
# radius), how far above that the squat ends, and how far below where they touched the seat
# they are asked once it touches (the weight let onto it); its seated pose (rad)
HIPS, CLEAR, PRESS = wp.constant(0.07), wp.constant(0.03), wp.constant(0.01)
SEATED_PITCH, SEATED_SPINE, SEATED_ARMS = wp.constant(0.45), wp.constant(0.3), wp.constant(0.3)
# stand_up: it leans up to FURTHER past its pitch while the CoM, led by LEAD s of its velocity,
# is not over the middle of the feet yet, then rises, the lean held over HOLD of the rise and
# the balance faded in over FADE of it, the hips kept where the shins lean at most TILT rad
FURTHER, LEAD = wp.constant(0.6), wp.constant(0.8)
HOLD, FADE, TILT = wp.constant(0.3), wp.constant(0.3), wp.constant(0.57)
LEANING = wp.constant(-1.0)  # stand_up's record[4] until it rises


@wp.func
def lean(u: float, first: float):
    """How far into its lean stand_up is at u s: a smoothstep to 1 over ``first`` s, then on to
    1 + FURTHER over as long again."""
    return smooth(u / first) + FURTHER * smooth(u / first - 1.0)


@wp.func
def lerp(a: float, b: float, f: float):
    return a + (b - a) * f


@wp.func
def pelvis_pitch(state: wp.array2d(dtype=float), i: int):
    """How far (rad) instance i's pelvis is pitched forward: its forward axis below level."""
    q = wp.quat(state[i, 4], state[i, 5], state[i, 6], state[i, 3])
    return wp.asin(wp.clamp(-wp.quat_rotate(q, wp.vec3(1.0, 0.0, 0.0))[2], -1.0, 1.0))


@wp.func
def ankles_z(x: wp.array3d(dtype=float), i: int, body: wp.array(dtype=int)):
    return 0.5 * (x[i, body[1], 2] + x[i, body[2], 2])


@wp.func
def put_pose(keys: wp.array3d(dtype=float), i: int, k: int, lead: float, x: wp.array3d(dtype=float),
             body: wp.array(dtype=int), legs: wp.array2d(dtype=float), pelvis: wp.vec2, h: float, pitch: float,
             height: float, reach: float, spine: float, arms: float, under: float):
    """Key k of instance i: both legs for the pelvis at XY ``pelvis`` facing h, pitched, the
    ankles ``height`` below the hips (at most reach (l1 + l2)) where the feet are, but moved
    sideways ``under`` of the way to below their hips; spine_flex, spine_bend, the hips' rotations
    and both shoulder_flex."""
    height = wp.min(height, reach * (legs[i, 1] + legs[i, 2]))
    left = wp.vec2(-wp.sin(h), wp.cos(h))
    for j in range(2):
        b = body[1 + j]
        foot = wp.vec2(x[i, b, 0], x[i, b, 1])
        off = (1.0 - 2.0 * float(j)) * legs[i, 3] - wp.dot(foot - pelvis, left)  # from below its hip, sideways
        put_leg(keys, i, j, k, lead, stance_leg(foot + under * off * left, pelvis, h, pitch, legs, i, j, height,
                                                reach))
    put_key(keys, i, 10, k, lead, spine)
    for c in range(11, 14):  # spine_bend, hip_rot_l, hip_rot_r
        put_key(keys, i, c, k, lead, 0.0)
    for c in range(14, 16):
        put_key(keys, i, c, k, lead, arms)


@wp.kernel
def sit_down_keys_kernel(state: wp.array2d(dtype=float), x: wp.array3d(dtype=float), com: wp.array2d(dtype=float),
                         body: wp.array(dtype=int), legs: wp.array2d(dtype=float), p: wp.array2d(dtype=float),
                         t: wp.array(dtype=float), rows: wp.array(dtype=int), touched: wp.array(dtype=float),
                         seat: wp.array(dtype=int), leads: wp.array(dtype=float), mid_foot: wp.vec3, reach: float,
                         keys: wp.array3d(dtype=float)):
    """The inputs and output as the module's docstring gives them, and: p [n, 9] per instance
    time and settle (s), kp, kd (s), the pelvis' pitch, spine_flex and shoulder_flex at the
    bottom of the squat (rad), the seat's height (m) and how far behind the middle of the feet
    the CoM's goal goes by then (m at body scale 1); touched [size] each instance's hips' height
    above its ankles when the seat first touched (m; -1 before, set so at t = 0); seat [S] the
    columns of state that are the seat group's support points.

    The squat: from standing, the hips to HIPS + CLEAR above the seat and the pose's pitch, spine
    and arms in proportion, a smoothstep over ``time``, balanced with the CoM's goal moved back
    by ``back`` in proportion; then over ``settle`` the hips on down to HIPS - CLEAR above it
    (but, once the seat has touched, no lower than PRESS below where they touched it while it
    touches, 3 PRESS while it does not: a body hovering just above the seat goes on down), the
    trunk and arms to the seated pose and the balance's weight from 1 to 0."""
    i = wp.tid()
    R, now, s = rows[i], t[i], legs[i, 0]
    time, settle = p[i, 0], p[i, 1]
    ankle = ankles_z(x, i, body)
    if now == 0.0:
        touched[R] = -1.0
    touching = float(0.0)
    for c in range(seat.shape[0]):
        touching = wp.max(touching, state[i, seat[c]])
    if touched[R] < 0.0 and touching > 0.5:
        touched[R] = x[i, body[0], 2] - ankle
    h = yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6])
    here = wp.vec2(x[i, body[0], 0], x[i, body[0], 1])
    v = wp.vec2(com[i, 3], com[i, 4])
    seated = p[i, 7] + HIPS * s - ankle  # the hips above the ankles when seated
    for k in range(leads.shape[0]):
        u = now + leads[k]
        g, r = smooth(u / time), smooth((u - time) / settle)
        height = lerp(lerp(reach * (legs[i, 1] + legs[i, 2]), seated + CLEAR * s, g), seated - CLEAR * s, r)
        if touched[R] >= 0.0:
            height = wp.max(height, touched[R] - PRESS * s * (1.0 + 2.0 * (1.0 - touching)))
        ref = mid_foot * s - wp.vec3(g * p[i, 8] * s, 0.0, 0.0)
        pelvis = here + (1.0 - r) * (balanced_pelvis(x, com, i, body, ref, 0.0, v, p[i, 2], p[i, 3]) - here)
        put_pose(keys, i, k, leads[k], x, body, legs, pelvis, h, lerp(g * p[i, 4], SEATED_PITCH, r), height, reach,
                 lerp(g * p[i, 5], SEATED_SPINE, r), lerp(g * p[i, 6], SEATED_ARMS, r), 0.0)


@wp.kernel
def stand_up_keys_kernel(state: wp.array2d(dtype=float), x: wp.array3d(dtype=float), com: wp.array2d(dtype=float),
                         body: wp.array(dtype=int), legs: wp.array2d(dtype=float), p: wp.array2d(dtype=float),
                         t: wp.array(dtype=float), rows: wp.array(dtype=int), record: wp.array2d(dtype=float),
                         cols: wp.array(dtype=int), leads: wp.array(dtype=float), mid_foot: wp.vec3, reach: float,
                         keys: wp.array3d(dtype=float)):
    """The inputs and output as the module's docstring gives them, and: p [n, 7] per instance
    lean and time (s), kp, kd (s), the pelvis' pitch, spine_flex and shoulder_flex to lean to
    (rad); record [size, 6] per instance, set at t = 0, the hips' height above the ankles, the
    pelvis' pitch, spine_flex and shoulder_flex_l then (m, rad), then how far it had leant
    (``lean``) and when (s) it began to rise (LEANING and 1e9 until then); cols [2] the columns
    of q of spine_flex and shoulder_flex_l.

    The lean: the pitch, spine and arms from where they were to the lean's pose over ``lean``
    s (and the pitch on, by up to FURTHER of it, over as long again), the pelvis asked where it
    is and the feet, light on the ground, set down below the hips sideways, until the CoM led by
    LEAD s of its velocity is over the middle of the feet; there the lean stops and the rise
    begins: over ``time`` s the hips go up to the legs' reach, the lean held over HOLD of it and
    then undone, the balance's weight from 0 to 1 over FADE of it (and the feet's move below the
    hips from 1 to 0), the hips no further forward of the ankles than shins leaning TILT rad put
    them at that height."""
    i = wp.tid()
    R, now, s, l1, l2 = rows[i], t[i], legs[i, 0], legs[i, 1], legs[i, 2]
    first, second = p[i, 0], p[i, 1]
    h = yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6])
    fwd = wp.vec2(wp.cos(h), wp.sin(h))
    if now == 0.0:
        record[R, 0] = x[i, body[0], 2] - ankles_z(x, i, body)
        record[R, 1] = pelvis_pitch(state, i)
        record[R, 2] = state[i, cols[0]]
        record[R, 3] = state[i, cols[1]]
        record[R, 4] = LEANING
        record[R, 5] = 1.0e9
    v = wp.vec2(com[i, 3], com[i, 4])
    if record[R, 4] == LEANING:
        at = between_feet(x, i, body, mid_foot * s, 0.0)
        if wp.dot(wp.vec2(com[i, 0] - at[0], com[i, 1] - at[1]) + LEAD * v, fwd) >= 0.0:
            record[R, 4] = lean(now, first)
            record[R, 5] = now
    here = wp.vec2(x[i, body[0], 0], x[i, body[0], 1])
    feet = 0.5 * wp.vec2(x[i, body[1], 0] + x[i, body[2], 0], x[i, body[1], 1] + x[i, body[2], 1])  # ankles' middle
    balanced = balanced_pelvis(x, com, i, body, mid_foot * s, 0.0, v, p[i, 2], p[i, 3])  # the same at every key
    for k in range(leads.shape[0]):
        u = now + leads[k]
        g = lean(u, first)
        if record[R, 4] != LEANING:
            g = wp.min(g, record[R, 4])
        rise = (u - record[R, 5]) / second  # of the rise (negative before it)
        height = lerp(record[R, 0], reach * (l1 + l2), smooth(rise))
        hold = 1.0 - smooth((rise - HOLD) / (1.0 - HOLD))
        pelvis = here + smooth(rise / FADE) * (balanced - here)
        if rise > 0.0:  # no further forward than the shins, at most TILT from upright, reach over the feet
            zk = l2 * wp.cos(TILT)
            most = l2 * wp.sin(TILT) - wp.sqrt(wp.max(l1 * l1 - (height - zk) * (height - zk), 0.0))
            pelvis -= wp.max(wp.dot(pelvis - feet, fwd) - most, 0.0) * fwd
        put_pose(keys, i, k, leads[k], x, body, legs, pelvis, h, lerp(record[R, 1], p[i, 4], g) * hold, height, reach,
                 lerp(record[R, 2], p[i, 5], wp.min(g, 1.0)) * hold, lerp(record[R, 3], p[i, 6], wp.min(g, 1.0)) * hold,
                 1.0 - smooth(rise / FADE))
