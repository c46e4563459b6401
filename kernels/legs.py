"""The legs' closed-form inverse kinematics (motions/legs.py, ``leg_ik``) in Warp, and the walk's
swing-leg correction (``swing_leg_correction``: the walk's keys kernel, kernels/walk.py, calls
it; ``swing_correction_kernel`` runs it over instances and key times).

Frames and angles as in motions/legs.py: the ankle (X, Y, Z) m from the hip joint in the frame
of an upright pelvis (X forward, Y left, Z up); the angles (hip_flex, hip_abd, knee_flex,
ankle_flex, ankle_inv) in rad, the foot level.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

vec5 = wp.types.vector(length=5, dtype=float)


@wp.func
def yaw(w: float, x: float, y: float, z: float):
    """The heading (rad, about +Z) of the quaternion (w, x, y, z): where its +X points, from above
    (the direction an upright pelvis of that orientation faces)."""
    return wp.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@wp.func
def leg_ik(p: wp.vec3, l1: float, l2: float, sign: float, reach: float):
    """The angles [5] that put the ankle at p from the hip (``sign`` +1 for the left leg, -1 for
    the right), the foot level with the pelvis; an ankle out of reach is put at ``reach`` times
    l1 + l2 along the same direction."""
    return leg_ik_up(p, wp.vec3(0.0, 0.0, 1.0), l1, l2, sign, reach)


@wp.func
def leg_ik_up(p: wp.vec3, up: wp.vec3, l1: float, l2: float, sign: float, reach: float):
    """leg_ik with the foot's sole normal to ``up`` (a unit vector in the pelvis' frame; (0, 0, 1):
    level with the pelvis, as leg_ik; a pelvis pitched forward by a keeps the foot level on the
    ground with (-sin a, 0, cos a))."""
    norm = wp.max(wp.length(p), 1.0e-9)
    d = wp.clamp(norm, 0.05, reach * (l1 + l2))
    knee = wp.acos(wp.clamp((d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0))
    vx = -l2 * wp.sin(knee)
    vz = -l1 - l2 * wp.cos(knee)  # the ankle in the thigh's frame (knee bent)
    p = p * (d / norm)
    roll = wp.asin(wp.clamp(p[1] / wp.abs(vz), -1.0, 1.0))  # abduction, as a rotation about +X
    flex = wp.atan2(p[2], p[0]) - wp.atan2(vz * wp.cos(roll), vx)
    if flex >= wp.pi:
        flex -= 2.0 * wp.pi
    elif flex < -wp.pi:
        flex += 2.0 * wp.pi
    # the ankle's two angles that turn the shin's frame to the sole's (motions/legs.py)
    cf, sf, cr, sr = wp.cos(flex), wp.sin(flex), wp.cos(roll), wp.sin(roll)
    ck, sk = wp.cos(knee), wp.sin(knee)
    tz = cf * up[2] - sf * up[0]
    t0, t1, t2 = cf * up[0] + sf * up[2], cr * up[1] + sr * tz, cr * tz - sr * up[1]  # up in the thigh's frame
    u0, u2 = ck * t0 - sk * t2, sk * t0 + ck * t2  # and in the shin's
    return vec5(flex, sign * roll, knee, -wp.atan2(u0, u2), sign * wp.asin(wp.clamp(t1, -1.0, 1.0)))


@wp.func
def leg_ik_turned(p: wp.vec3, turn: float, l1: float, l2: float, sign: float, reach: float):
    """leg_ik (the foot level with the pelvis) with the foot turned by ``turn`` (rad, about the
    pelvis' +Z, to the left) from the pelvis' heading: the angles [5] and the hip's rotation
    (hip_rot, rad). The leg is solved in a frame turned with the foot, and the hip's three
    angles that give the same thigh found from its orientation R_z(turn) R_y(-flex) R_x(roll) =
    R_y(-flex') R_x(roll') R_z(rot') (the hip's joints in their order; hip_rot's axis is -Z on the
    left, +Z on the right); below the hip the leg is as solved."""
    c, s = wp.cos(turn), wp.sin(turn)
    a = leg_ik(wp.vec3(c * p[0] + s * p[1], c * p[1] - s * p[0], p[2]), l1, l2, sign, reach)
    R = wp.quat_to_matrix(wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), turn)
                          * wp.quat_from_axis_angle(wp.vec3(0.0, 1.0, 0.0), -a[0])
                          * wp.quat_from_axis_angle(wp.vec3(1.0, 0.0, 0.0), sign * a[1]))
    roll = wp.asin(wp.clamp(-R[1, 2], -1.0, 1.0))
    return vec5(-wp.atan2(R[0, 2], R[2, 2]), sign * roll, a[2], a[3], a[4]), -sign * wp.atan2(R[1, 0], R[1, 1])


@wp.func
def swing_leg_correction(pelvis: wp.quat, roll: float, ankle: wp.vec4, hip_z: float, place: float, l1: float,
                         l2: float, sign: float, pitch_share: float, reach: float):
    """The correction [5] (rad) of a swing leg's angles (``sign`` +1 for the left leg, -1 for the
    right) that sends its ankle, planned at ``ankle`` (m: X, Y, Z from the hip of an upright
    pelvis facing the walk's heading, and its height above the ground, at the instance's scale),
    ``place`` m further left, at the planned height above the ground from the hip's height
    ``hip_z`` (m, world), for the pelvis tilted by its roll ``roll`` (rad) and ``pitch_share`` of
    its pitch (from its orientation ``pelvis``, Warp xyzw): leg_ik for the tilted pelvis less
    leg_ik for the planned one. l1, l2: the thigh's and the shin's lengths (m)."""
    # the pelvis' tilt without its yaw: its roll, and pitch_share of its pitch
    pitch = -pitch_share * wp.asin(wp.clamp(wp.quat_rotate(pelvis, wp.vec3(1.0, 0.0, 0.0))[2], -1.0, 1.0))
    tilt = wp.quat_from_axis_angle(wp.vec3(0.0, 1.0, 0.0), pitch) * wp.quat_from_axis_angle(
        wp.vec3(1.0, 0.0, 0.0), roll)
    a = wp.vec3(ankle[0], ankle[1], ankle[2])
    walk = wp.vec3(a[0], a[1] + place, ankle[3] - hip_z)
    return leg_ik(wp.quat_rotate_inv(tilt, walk), l1, l2, sign, reach) - leg_ik(a, l1, l2, sign, reach)


@wp.kernel
def swing_correction_kernel(pelvis: wp.array(dtype=wp.quat), roll: wp.array(dtype=float),
                            ankle: wp.array3d(dtype=float), hip_z: wp.array(dtype=float),
                            place: wp.array(dtype=float), l1: wp.array(dtype=float), l2: wp.array(dtype=float),
                            swing: wp.array(dtype=int), ramp: wp.array(dtype=float), pitch_share: float,
                            reach: float, out: wp.array4d(dtype=float)):
    """out [n, 2 (left, right), K, 5]: swing_leg_correction of the swing leg (``swing`` [n]: 0
    left, 1 right) for each instance's pelvis [n] (Warp xyzw), roll [n], ankle [n, K, 4], hip_z
    [n], place [n], l1, l2 [n], times ``ramp`` [n]. Zero for the other leg, and for both where
    ``swing`` is -1."""
    i, k = wp.tid()
    for j in range(2):
        for c in range(5):
            out[i, j, k, c] = 0.0
    j = swing[i]
    if j < 0:
        return
    corr = swing_leg_correction(pelvis[i], roll[i], wp.vec4(ankle[i, k, 0], ankle[i, k, 1], ankle[i, k, 2],
                                                            ankle[i, k, 3]),
                                hip_z[i], place[i], l1[i], l2[i], 1.0 - 2.0 * float(j), pitch_share, reach)
    for c in range(5):
        out[i, j, k, c] = ramp[i] * corr[c]
