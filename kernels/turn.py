"""The library turn's keys (motions/turn.py: ``turn``, turning in place) on the simulation's
device: a side step's parts (kernels/side_step.py) with no width and a turn instead. The CoM's
goal goes over the trailing foot, the leading foot is set down turned about the feet's middle,
the goal goes over it, the trailing foot is turned after it and the goal comes back between
them; the pelvis turns while both feet are down, through the hips' rotations. Written as
Simulation.upload_keys packs keys, for the spline fit on the device.

Angles in rad, lengths in m, times in s; world axes, Z up. Legs: 0 left, 1 right.
"""

import warp as wp

from .legs import leg_ik_turned, yaw
from .side_step import lift, ramp
from .stand import balanced_pelvis, from_hip, put_key, put_leg

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def turned(p: wp.vec2, about: wp.vec2, a: float):
    """p (world XY) turned by a (rad, to the left) about ``about``."""
    d = p - about
    return about + wp.vec2(wp.cos(a) * d[0] - wp.sin(a) * d[1], wp.sin(a) * d[0] + wp.cos(a) * d[1])


@wp.func
def turned_leg(foot: wp.vec2, facing: float, pelvis: wp.vec2, h: float, legs: wp.array2d(dtype=float), i: int,
               j: int, depth: float, reach: float):
    """Leg j's angles [5] and hip rotation (rad) for the upright pelvis at XY ``pelvis`` facing
    h (rad), the ankle ``depth`` m below the hip at XY ``foot`` (world), the foot level and facing
    ``facing`` (rad); legs as stance_leg's (kernels/stand.py)."""
    d = from_hip(foot, pelvis, h, legs, i, j)
    turn = facing - h
    turn = turn - 2.0 * wp.pi * wp.round(turn / (2.0 * wp.pi))  # within half a turn
    return leg_ik_turned(wp.vec3(d[0], d[1], -depth), turn, legs[i, 1], legs[i, 2], 1.0 - 2.0 * float(j), reach)


@wp.kernel
def turn_keys_kernel(state: wp.array2d(dtype=float), x: wp.array3d(dtype=float), com: wp.array2d(dtype=float),
                     body: wp.array(dtype=int), legs: wp.array2d(dtype=float), p: wp.array2d(dtype=float),
                     t: wp.array(dtype=float), rows: wp.array(dtype=int), start: wp.array3d(dtype=float),
                     leads: wp.array(dtype=float), mid_foot: wp.vec3, reach: float, keys: wp.array3d(dtype=float)):
    """Launched over n instances. Inputs: state [n, >= nq + nv] their q, then qd; x [n, nbody, 7]
    the bodies' world poses (position, quaternion wxyz) and com [n, 6] the CoM and its velocity,
    as wa.dynamics.body_motion_on_device gives them; body [3] the pelvis', left and right foot's
    numbers in x; legs [n, 4] each instance's body scale, thigh and shin lengths and the hip
    joints' distance from the pelvis' sagittal plane (m); p [n, 10] per instance the angle (rad,
    to the left; the foot on that side leads), the time (s), how far the CoM's goal goes onto
    each foot (the share of the way from between the feet to its middle), the swing's height (m
    at body scale 1), kp and kd (s), and when its parts 1 to 4 end (s; motions/side_step.py's
    part_ends); t [n] s since the turn began; rows [n] the instances' numbers, whose record
    ``start`` [size, 3, 3] (the left ankle's, the right ankle's and the pelvis' world X, Y and
    heading when the turn began) is set at t = 0; leads [K] s, the keys' times ahead; mid_foot
    the middle of the sole in the foot's frame at scale 1 (m); reach (of l1 + l2) the stance
    legs' ankles below their hips. Output: keys [n, 14, 2 K], per DOF (hip_flex, hip_abd,
    knee_flex, ankle_flex, ankle_inv of the left leg, then the right's, then spine_flex,
    spine_bend, hip_rot_l, hip_rot_r) the K key times, then their values.

    At each key time the pelvis faces the heading it began with, turned by half the angle times
    a smoothstep over part 3 and half over part 5, and is sent by the balance law
    (kernels/stand.py) to put the CoM over its goal; a foot in its swing goes from where it
    stood, turned by the angle times a smoothstep over its swing about the middle of the ankles
    at the start, lifted on a sine, and turns as much; the other is posed where it is. The legs
    are posed in closed form for that pelvis (the hips lowered as a side step's of no width),
    each foot level and facing its own heading (the foot's, or in its swing, the one it turns
    to) through its hip's three angles (kernels/legs.py: leg_ik_turned); the spine straight."""
    i = wp.tid()
    R, now = rows[i], t[i]
    if now == 0.0:
        for j in range(3):
            at = body[(j + 1) % 3]
            start[R, j, 0] = x[i, at, 0]
            start[R, j, 1] = x[i, at, 1]
            start[R, j, 2] = yaw(x[i, at, 3], x[i, at, 4], x[i, at, 5], x[i, at, 6])
    s = legs[i, 0]
    angle, T, share, high = p[i, 0], p[i, 1], p[i, 2], p[i, 3] * s
    v = wp.vec2(com[i, 3], com[i, 4])
    side, lead = float(1.0), int(0)
    if angle < 0.0:
        side, lead = -1.0, 1
    a, b, c, d = float(p[i, 6]), float(p[i, 7]), float(p[i, 8]), float(p[i, 9])
    about = 0.5 * (wp.vec2(start[R, 0, 0], start[R, 0, 1]) + wp.vec2(start[R, 1, 0], start[R, 1, 1]))
    depth = reach * (legs[i, 1] + legs[i, 2])
    far = legs[i, 3] * share  # the leg farthest from its foot, the pelvis share of the way onto the other
    low = depth - wp.sqrt(wp.max(depth * depth - far * far, 0.0))
    for k in range(leads.shape[0]):
        u = now + leads[k]
        h = start[R, 2, 2] + 0.5 * angle * (ramp(u, b, c) + ramp(u, d, T))
        toward = side * share * (2.0 * ramp(u, b, c) - ramp(u, 0.0, a) - ramp(u, d, T))
        pelvis = balanced_pelvis(x, com, i, body, mid_foot * s, toward, v, p[i, 4], p[i, 5])
        ankle = depth - low * (ramp(u, 0.0, a) - ramp(u, d, T))
        for j in range(2):
            bj = body[1 + j]
            foot = wp.vec2(x[i, bj, 0], x[i, bj, 1])
            facing = yaw(x[i, bj, 3], x[i, bj, 4], x[i, bj, 5], x[i, bj, 6])
            u0, u1 = a, b  # the leading foot's swing
            if j != lead:
                u0, u1 = c, d  # the trailing foot's
            down = ankle
            if u > u0 and u < u1:
                turn = angle * ramp(u, u0, u1)
                foot = turned(wp.vec2(start[R, j, 0], start[R, j, 1]), about, turn)
                facing = start[R, j, 2] + turn
                down -= high * lift(u, u0, u1)
            angles, rot = turned_leg(foot, facing, pelvis, h, legs, i, j, down, reach)
            put_leg(keys, i, j, k, leads[k], angles)
            put_key(keys, i, 12 + j, k, leads[k], rot)
        for e in range(10, 12):  # spine_flex, spine_bend
            put_key(keys, i, e, k, leads[k], 0.0)
