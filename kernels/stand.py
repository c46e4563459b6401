"""The library stand's keys (motions/stand.py, ``Stand.keys``) on the simulation's device: the
pelvis sent by the balance law over the feet, both legs posed for it in closed form (legs.py's
``leg_ik``) from where the feet are, the spine straight; written as Simulation.upload_keys
packs keys, for the spline fit on the device. The balance law (``balanced_pelvis``) and the
legs' pose (``stance_leg``) are the jump's too (kernels/jump.py).

Angles in rad, lengths in m, times in s; world axes, Z up. Legs: 0 left, 1 right.
"""

import warp as wp

from .legs import leg_ik_up, vec5, yaw

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def put_key(keys: wp.array3d(dtype=float), i: int, c: int, k: int, lead: float, value: float):
    """Key k of DOF column c of instance i in keys [n, D, 2 K] (Simulation.upload_keys' layout:
    the K times, then the K values): its time ``lead`` (s ahead) and its value."""
    keys[i, c, k] = lead
    keys[i, c, keys.shape[2] // 2 + k] = value


@wp.func
def put_leg(keys: wp.array3d(dtype=float), i: int, j: int, k: int, lead: float, a: vec5):
    """Key k of leg j's five angles a (columns 5 j to 5 j + 4, as stance_leg gives them)."""
    for c in range(5):
        put_key(keys, i, 5 * j + c, k, lead, a[c])


@wp.func
def between_feet(x: wp.array3d(dtype=float), i: int, body: wp.array(dtype=int), ref: wp.vec3, toward: float):
    """The middle of instance i's feet's points ``ref`` (m in the foot's frame, at the
    instance's scale), or ``toward`` of the way from there to the left foot's (-1: the right
    one's), in the world (m). x [n, nbody, 7] the bodies' poses (position, quaternion wxyz); body
    [3] the pelvis', left and right foot's numbers in x."""
    at = wp.vec3(0.0, 0.0, 0.0)
    for j in range(2):
        b = body[1 + j]
        r = wp.quat(x[i, b, 4], x[i, b, 5], x[i, b, 6], x[i, b, 3])
        at += (0.5 + (0.5 - float(j)) * toward) * (wp.vec3(x[i, b, 0], x[i, b, 1], x[i, b, 2]) + wp.quat_rotate(r, ref))
    return at


@wp.func
def balanced_pelvis(x: wp.array3d(dtype=float), com: wp.array2d(dtype=float), i: int, body: wp.array(dtype=int),
                    ref: wp.vec3, toward: float, v: wp.vec2, kp: float, kd: float):
    """Where instance i's pelvis should be (world XY, m): moved so that the CoM goes to -(kp e + kd
    v) from ``between_feet`` (x, i, body, ref, toward), e its offset from there, v a horizontal
    velocity (m/s); com [n, 6] the CoM and its velocity."""
    at = between_feet(x, i, body, ref, toward)
    e = wp.vec2(com[i, 0] - at[0], com[i, 1] - at[1])
    p = body[0]
    return wp.vec2(x[i, p, 0], x[i, p, 1]) - (kp * e + kd * v) - e


@wp.func
def from_hip(foot: wp.vec2, pelvis: wp.vec2, h: float, legs: wp.array2d(dtype=float), i: int, j: int):
    """``foot`` (world XY) from leg j's hip joint for the pelvis at XY ``pelvis`` facing h (rad):
    ahead and to the left along that heading (m); legs as stance_leg's."""
    left = wp.vec2(-wp.sin(h), wp.cos(h))
    d = foot - (pelvis + (1.0 - 2.0 * float(j)) * legs[i, 3] * left)
    return wp.vec2(wp.dot(d, wp.vec2(wp.cos(h), wp.sin(h))), wp.dot(d, left))


@wp.func
def stance_leg(foot: wp.vec2, pelvis: wp.vec2, h: float, pitch: float, legs: wp.array2d(dtype=float), i: int,
               j: int, depth: float, reach: float):
    """Leg j's angles [5] for the pelvis at XY ``pelvis`` facing its heading h (rad), upright or
    pitched forward by ``pitch`` (rad, about its hips), the ankle ``depth`` m below the hip at XY
    ``foot`` (world), the foot level; legs [n, 4] each instance's body scale, thigh and shin
    lengths and the hip joints' distance from the pelvis' sagittal plane (m)."""
    d = from_hip(foot, pelvis, h, legs, i, j)
    c, s = wp.cos(pitch), wp.sin(pitch)
    return leg_ik_up(wp.vec3(c * d[0] + s * depth, d[1], s * d[0] - c * depth), wp.vec3(-s, 0.0, c),
                     legs[i, 1], legs[i, 2], 1.0 - 2.0 * float(j), reach)


@wp.kernel
def stand_keys_kernel(state: wp.array2d(dtype=float), nq: int, x: wp.array3d(dtype=float), com: wp.array2d(dtype=float),
                      body: wp.array(dtype=int), legs: wp.array2d(dtype=float), gains: wp.array2d(dtype=float),
                      mid_foot: wp.vec3, lead: float, reach: float, keys: wp.array3d(dtype=float)):
    """Launched over n instances. Inputs: state [n, >= nq + nv] their q, then qd (MuJoCo's
    layout: qd's first two columns the root's horizontal velocity, m/s); x [n, nbody, 7] the
    bodies' world poses (position, quaternion wxyz) and com [n, 6] the CoM and its velocity, as
    wa.dynamics.body_motion_on_device gives them; body [3] the pelvis', left and right foot's
    numbers in x; legs [n, 4] each instance's body scale, thigh and shin lengths and the hip
    joints' distance from the pelvis' sagittal plane (m); gains [n, 2] kp and kd (s); mid_foot
    the middle of the sole in the foot's frame at scale 1 (m); lead (s) the key's time ahead;
    reach (of l1 + l2) the ankles' depth below the hips. Output: keys [n, 14, 2], per DOF (hip_flex,
    hip_abd, knee_flex, ankle_flex, ankle_inv of the left leg, then the right's, then spine_flex,
    spine_bend, hip_rot_l and hip_rot_r) the key's time, then its value.

    The CoM should move to -(kp e + kd v) from the middle of the feet, e its horizontal offset
    from there and v the root's velocity: so the pelvis is sent by the difference, upright,
    facing its heading, the ankles reach (l1 + l2) below the hips, where the feet are; the spine
    straight and the hips' rotations 0, as the legs' closed form takes them."""
    i = wp.tid()
    pelvis = balanced_pelvis(x, com, i, body, mid_foot * legs[i, 0], 0.0, wp.vec2(state[i, nq], state[i, nq + 1]),
                             gains[i, 0], gains[i, 1])
    h = yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6])
    depth = reach * (legs[i, 1] + legs[i, 2])
    for j in range(2):
        b = body[1 + j]
        put_leg(keys, i, j, 0, lead, stance_leg(wp.vec2(x[i, b, 0], x[i, b, 1]), pelvis, h, 0.0, legs, i, j, depth,
                                                reach))
    for c in range(10, 14):  # the spine straight, the hips' rotations 0
        put_key(keys, i, c, 0, lead, 0.0)
