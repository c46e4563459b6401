"""The library's balanced postures' keys (motions/posture.py: ``squat``, ``bow``, ``weight_shift``)
on the simulation's device: the stand's balance law and leg pose (kernels/stand.py) for a pose
that goes from standing to a target in ``time`` s, holds it ``hold`` s and comes back in
``time`` s: the knees bent (the hips that lowers), the pelvis pitched forward about its hips,
the spine flexed, the CoM's goal moved toward one foot, and some DOFs keyed in proportion (the
neck, the arms); written as Simulation.upload_keys packs keys, for the spline fit on the device.

Angles in rad, lengths in m, times in s; world axes, Z up. Legs: 0 left, 1 right.
"""

import warp as wp

from .jump import smooth
from .legs import yaw
from .stand import balanced_pelvis, put_key, put_leg, stance_leg

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.func
def posture_share(u: float, time: float, hold: float):
    """How far into its pose a posture is at u s since it began (0 standing, 1 the target): a
    smoothstep up over ``time``, ``hold`` at 1, a smoothstep down over ``time``."""
    if u < time + hold:
        return smooth(u / time)
    return 1.0 - smooth((u - time - hold) / time)


@wp.kernel
def posture_keys_kernel(state: wp.array2d(dtype=float), x: wp.array3d(dtype=float),
                        com: wp.array2d(dtype=float), body: wp.array(dtype=int), legs: wp.array2d(dtype=float),
                        p: wp.array2d(dtype=float), t: wp.array(dtype=float), extra: wp.array(dtype=int),
                        leads: wp.array(dtype=float), mid_foot: wp.vec3, reach: float, keys: wp.array3d(dtype=float)):
    """Launched over n instances. Inputs: state [n, >= nq + nv] their q, then qd (MuJoCo's layout);
    x [n, nbody, 7] the bodies' world poses (position, quaternion wxyz) and com [n, 6] the CoM and
    its velocity, as wa.dynamics.body_motion_on_device gives them; body [3] the pelvis', left and
    right foot's numbers in x; legs [n, 4] each instance's body scale, thigh and shin lengths and
    the hip joints' distance from the pelvis' sagittal plane (m); p [n, 10] per instance time, hold
    (s), kp, kd (s), and the target: the knees' bend, the pelvis' pitch forward, spine_flex (rad),
    how far the CoM's goal goes toward the left foot (-1: over the right one's middle, 0: between
    them, 1: over the left one's), and two more angles (rad) for the extra DOFs; t [n] s since the
    posture began; extra [E] for each DOF keyed after the fourteen, the column of p (8 or 9) its
    target is in; leads [K] s, the keys' times ahead; mid_foot the middle of the sole in the foot's
    frame at scale 1 (m); reach (of l1 + l2) the farthest an ankle is put from its hip. Output: keys
    [n, 14 + E, 2 K], per DOF (hip_flex, hip_abd, knee_flex, ankle_flex, ankle_inv of the left leg,
    then the right's, then spine_flex, spine_bend, hip_rot_l, hip_rot_r, then the extra DOFs) the K
    key times, then their values.

    At each key time the pose is ``posture_share`` of the target; the CoM should move to -(kp e
    + kd v) from its goal, e its horizontal offset from there and v its velocity: so the
    pelvis is sent by the difference, facing its heading, pitched, the ankles as far below the
    hips as the knees' bend puts them (at most reach (l1 + l2)), where the feet are, level; the
    hips' rotations 0, as the legs' closed form takes them (a walk leaves them turned)."""
    i = wp.tid()
    s, l1, l2 = legs[i, 0], legs[i, 1], legs[i, 2]
    h = yaw(state[i, 3], state[i, 4], state[i, 5], state[i, 6])
    v = wp.vec2(com[i, 3], com[i, 4])
    for k in range(leads.shape[0]):
        f = posture_share(t[i] + leads[k], p[i, 0], p[i, 1])
        pelvis = balanced_pelvis(x, com, i, body, mid_foot * s, f * p[i, 7], v, p[i, 2], p[i, 3])
        bend = f * p[i, 4]
        depth = wp.min(wp.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * wp.cos(bend)), reach * (l1 + l2))
        for j in range(2):
            b = body[1 + j]
            put_leg(keys, i, j, k, leads[k],
                    stance_leg(wp.vec2(x[i, b, 0], x[i, b, 1]), pelvis, h, f * p[i, 5], legs, i, j, depth, reach))
        put_key(keys, i, 10, k, leads[k], f * p[i, 6])
        for c in range(11, 14):  # spine_bend, hip_rot_l, hip_rot_r
            put_key(keys, i, c, k, leads[k], 0.0)
        for e in range(extra.shape[0]):
            put_key(keys, i, 14 + e, k, leads[k], f * p[i, extra[e]])
