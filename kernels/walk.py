"""The library walk's keys (motions/walk.py, ``Walk.keys``) from its plan and the state, over
instances and key times: the plan's poses with the walk's corrections (lateral balance, the
stance hip giving way to the roll, heading, the swing leg in the world and its held correction,
arm swing), written as Simulation.upload_keys packs keys, for the spline fit on the device.

Angles in rad, lengths in m, times in s. Plan tables: Q [plans, G, C] the plan's poses of the
walk's C = len(walk.DOFS) planned DOFs on the plan's grid; ankle [plans, G, 2, 4] the planned
ankles (X, Y, Z from the hip of an upright pelvis, and the height above the ground, at body
scale 1). Legs: 0 left, 1 right.
"""

import warp as wp

from .legs import swing_leg_correction, vec5

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.struct
class WalkTick:
    """What Walk.keys computed on the host for each of its n instances this tick."""

    plan: wp.array(dtype=int)  # [n] plan number (rows of the plan tables)
    grid: wp.array2d(dtype=int)  # [n, K] plan grid point of each key
    swing: wp.array(dtype=int)  # [n] the swinging leg, -1 none
    walking: wp.array(dtype=int)  # [n] 1 once the steps have begun
    u: wp.array(dtype=float)  # [n] share of the single support gone
    lean: wp.array(dtype=float)  # [n] rad: the stance legs' hip_abd and ankle_inv turned by -lean (left), +lean (right)
    roll: wp.array(dtype=float)  # [n] rad: the pelvis' roll (left side up)
    roll_rate: wp.array(dtype=float)  # [n] rad/s
    sway: wp.array(dtype=float)  # [n] the stance hip's give to the roll
    land: wp.array(dtype=float)  # [n] rad: the swing hip_rot's turn at the touch-down
    turn: wp.array2d(dtype=float)  # [n, 2] rad: each stance hip_rot's turn
    pelvis: wp.array(dtype=wp.quat)  # [n] the pelvis' orientation (Warp xyzw)
    hip_z: wp.array(dtype=float)  # [n] m: the swing leg's hip joint's height (world)
    place: wp.array(dtype=float)  # [n] m: the swing foot moved this far left (walk frame)
    ramp: wp.array(dtype=float)  # [n] share of the swing correction ramped in
    scale: wp.array(dtype=float)  # [n] body scale
    l1: wp.array(dtype=float)  # [n] m: the thigh's length
    l2: wp.array(dtype=float)  # [n] m: the shin's length
    decay: wp.array(dtype=float)  # [n] the held correction's decay since the last tick
    arms: wp.array(dtype=float)  # [n] the arms' swing against the legs


@wp.kernel
def walk_keys_kernel(Q: wp.array3d(dtype=float), ankle: wp.array4d(dtype=float), tick: WalkTick,
                     leads: wp.array(dtype=float), cols: wp.array2d(dtype=int), held_mask: wp.array(dtype=float),
                     pitch_share: float, reach: float, held_in: wp.array4d(dtype=float),
                     keys: wp.array3d(dtype=float), held_out: wp.array4d(dtype=float)):
    """Launched over [n, K] (instance, key). Inputs: the plan tables Q, ankle (module docstring);
    tick; leads [K] (s ahead of now, each key's time); cols [2, 6] each leg's columns in Q of its
    hip_flex, hip_abd, knee_flex, ankle_flex, ankle_inv (the swing correction's joints, in that
    order) and hip_rot; held_mask [5] which of those joints keep their correction after the
    swing; pitch_share, reach (of l1 + l2, the IK's farthest ankle); held_in [n, 2, K, 5] each
    leg's kept correction. Outputs: keys [n, C + 2, 2 K], per DOF (the C planned ones, then the
    left and right shoulder_flex) the key times leads [K], then the values [K]; held_out [n, 2,
    K, 5], the correction to keep (the held joints')."""
    i, k = wp.tid()
    K = leads.shape[0]
    C = Q.shape[2]
    r = tick.plan[i]
    g = tick.grid[i, k]
    for c in range(C):
        keys[i, c, k] = leads[k]
        keys[i, c, K + k] = Q[r, g, c]
    swing = tick.swing[i]
    walking = tick.walking[i]
    give = tick.sway[i] * (tick.roll[i] + tick.roll_rate[i] * leads[k])  # the stance hip's, at this key's time
    for j in range(2):
        sign = 1.0 - 2.0 * float(j)
        stance = walking == 1 and swing != j  # both legs in double support
        lean = float(0.0)
        if stance:
            lean = sign * tick.lean[i]
        abd = lean
        if swing == 1 - j:
            abd += sign * give
        keys[i, cols[j, 1], K + k] -= abd
        keys[i, cols[j, 4], K + k] -= lean
        rot = float(0.0)
        if swing == j:
            rot = tick.land[i] * tick.u[i]
        elif stance:
            rot = tick.turn[i, j]
        keys[i, cols[j, 5], K + k] += sign * rot
        # the swing leg's correction; after its swing, that of its held joints, decaying
        s = tick.scale[i]
        for c in range(5):
            held_out[i, j, k, c] = 0.0
        if walking == 1:
            corr = vec5()
            if swing == j:
                a = wp.vec4(ankle[r, g, j, 0] * s, ankle[r, g, j, 1] * s, ankle[r, g, j, 2] * s, ankle[r, g, j, 3] * s)
                corr = tick.ramp[i] * swing_leg_correction(tick.pelvis[i], tick.roll[i], a, tick.hip_z[i],
                                                           tick.place[i], tick.l1[i], tick.l2[i], sign,
                                                           pitch_share, reach)
            else:
                for c in range(5):
                    corr[c] = held_in[i, j, k, c] * tick.decay[i]
            for c in range(5):
                keys[i, cols[j, c], K + k] += corr[c]
                held_out[i, j, k, c] = corr[c] * held_mask[c]
    arm = 0.5 * tick.arms[i] * (keys[i, cols[1, 0], K + k] - keys[i, cols[0, 0], K + k])
    for j in range(2):
        keys[i, C + j, k] = leads[k]
        keys[i, C + j, K + k] = (1.0 - 2.0 * float(j)) * arm
