"""The library's sideways steps' keys (motions/side_step.py: ``step_left``, ``step_right``) on the
simulation's device: the stand's balance law and leg pose (kernels/stand.py) with the CoM's
goal moved over the trailing foot, the leading foot stepped out, the goal moved over it, the
trailing foot brought after it and the goal back between them; written as
Simulation.upload_keys packs keys, for the spline fit on the device.

Angles in rad, lengths in m, times in s; world axes, Z up. Legs: 0 left, 1 right.
"""

import warp as wp

from .jump import smooth
from .legs import yaw
from .stand import balanced_pelvis, put_key, put_leg, stance_leg

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def ramp(u: float, a: float, b: float):
    """A smoothstep from 0 at u = a to 1 at u = b."""
    return smooth((u - a) / (b - a))


@wp.func
def lift(u: float, a: float, b: float):
    """A swing's height as a share of its most: sin over (a, b), 0 outside."""
    return wp.sin(wp.pi * wp.clamp((u - a) / (b - a), 0.0, 1.0))


@wp.kernel
def side_step_keys_kernel(state: wp.array2d(dtype=float), x: wp.array3d(dtype=float),
                          com: wp.array2d(dtype=float), body: wp.array(dtype=int), legs: wp.array2d(dtype=float),
                          p: wp.array2d(dtype=float), t: wp.array(dtype=float), rows: wp.array(dtype=int),
                          start: wp.array3d(dtype=float), leads: wp.array(dtype=float),
                          mid_foot: wp.vec3, reach: float, keys: wp.array3d(dtype=float)):
    """Launched over n instances. Inputs: state [n, >= nq + nv] their q, then qd; x [n, nbody, 7] the
    bodies' world poses (position, quaternion wxyz) and com [n, 6] the CoM and its velocity, as
    wa.dynamics.body_motion_on_device gives them; body [3] the pelvis', left and right foot's
    numbers in x; legs [n, 4] each instance's body scale, thigh and shin lengths and the hip joints'
    distance from the pelvis' sagittal plane (m); p [n, 11] per instance the side (+1: to the left,
    the left foot leading; -1: to the right), the width (m), the time (s), how far the CoM's goal
    goes onto each foot (the share of the way from between the feet to its middle), the swing's
    height (m at body scale 1), kp and kd (s), and when its parts 1 to 4 end (s;
    motions/side_step.py); t [n] s since the step began; rows [n] the instances' numbers, whose
    record ``start`` [size, 2, 2] (the left and right ankle's world XY when the step began) is set
    at t = 0; leads [K] s, the keys' times ahead; mid_foot the middle of the sole in the foot's
    frame at scale 1 (m); reach (of l1 + l2) the stance legs' ankles below their hips. Output: keys
    [n, 14, 2 K], per DOF (hip_flex, hip_abd, knee_flex, ankle_flex, ankle_inv of the left leg, then
    the right's, then spine_flex, spine_bend, hip_rot_l, hip_rot_r) the K key times, then their
    values.

    At each key time the CoM should move to -(kp e + kd v) from its goal, e its horizontal
    offset from there and v its velocity; the pelvis is sent by the difference, upright, facing
    its heading; a foot in its swing goes from where it was at the start ``width`` m sideways,
    lifted on a sine, the other is posed where it is; the ankles reach (l1 + l2) below the hips,
    less as much as the leg farthest from its foot needs to reach it over the step (ramped in
    over the first part and out over the last); the spine straight and the hips' rotations 0, as the
    legs' closed form takes them (a walk leaves them turned)."""
    i = wp.tid()
    R, now = rows[i], t[i]
    if now == 0.0:
        for j in range(2):
            start[R, j, 0] = x[i, body[1 + j], 0]
            start[R, j, 1] = x[i, body[1 + j], 1]
    s, l1, l2 = legs[i, 0], legs[i, 1], legs[i, 2]
    side, width, T, share, high = p[i, 0], p[i, 1], p[i, 2], p[i, 3], p[i, 4] * s
    h = yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6])
    left = wp.vec2(-wp.sin(h), wp.cos(h))
    v = wp.vec2(com[i, 3], com[i, 4])
    lead = int(0)
    if side < 0.0:
        lead = 1
    a, b, c, d = float(p[i, 7]), float(p[i, 8]), float(p[i, 9]), float(p[i, 10])  # s: when parts 1 to 4 end
    depth = reach * (l1 + l2)
    # the hips lowered through the step so that the leg farthest from its foot reaches it (the
    # pelvis share of the way from between the feet to the near one, the feet width + hip width apart)
    far = (2.0 * legs[i, 3] + width) * (1.0 + share) * 0.5 - legs[i, 3]
    low = depth - wp.sqrt(wp.max(depth * depth - far * far, 0.0))
    for k in range(leads.shape[0]):
        u = now + leads[k]
        drop = low * (ramp(u, 0.0, a) - ramp(u, d, T))
        toward = side * share * (2.0 * ramp(u, b, c) - ramp(u, 0.0, a) - ramp(u, d, T))
        pelvis = balanced_pelvis(x, com, i, body, mid_foot * s, toward, v, p[i, 5], p[i, 6])
        for j in range(2):
            bj = body[1 + j]
            foot = wp.vec2(x[i, bj, 0], x[i, bj, 1])
            ankle = depth - drop  # below the hip
            u0, u1 = a, b  # the leading foot's swing
            if j != lead:
                u0, u1 = c, d  # the trailing foot's
            if u > u0 and u < u1:
                foot = wp.vec2(start[R, j, 0], start[R, j, 1]) + ramp(u, u0, u1) * side * width * left
                ankle -= high * lift(u, u0, u1)
            put_leg(keys, i, j, k, leads[k], stance_leg(foot, pelvis, h, 0.0, legs, i, j, ankle, reach))
        for e in range(10, 14):  # spine_flex, spine_bend, hip_rot_l, hip_rot_r
            put_key(keys, i, e, k, leads[k], 0.0)
