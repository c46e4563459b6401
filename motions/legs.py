"""Leg geometry of the built-in humanoid, for movements that pose the legs from foot positions.

Each leg is hip_flex (about -Y), hip_abd (about +X on the left, -X on the right), knee_flex
(about +Y) and ankle_flex (about -Y), ankle_inv (about -X on the left, +X on the right), with
hip_rot and knee_rot at 0; the thigh and the shin are straight segments of lengths l1 (hip to
knee) and l2 (knee to ankle), taken per variant from the character's body offsets.
``leg_ik`` solves that chain in closed form, vectorised over instances, and ``leg_ik_turned``
with the foot turned from the pelvis' heading (hip_rot about -Z on the left, +Z on the right);
kernels/legs.py has both in Warp, with the walk's swing-leg correction (``swing_correction`` runs
that over instances; the walk's keys kernel, kernels/walk.py, calls it for each swing leg at every
tick).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from warpanim._warp import constant_array, device_array, resolve_device
from warpanim.dynamics import in_turn_on_cuda
from warpanim.kernels.legs import swing_correction_kernel
from warpanim.rotations import qrot

SIDE_SIGN = {"l": 1.0, "r": -1.0}  # +Y is the left side
JOINTS = ("hip_flex", "hip_abd", "knee_flex", "ankle_flex", "ankle_inv")  # of each leg, as leg_ik returns their angles
REACH = 0.999  # of l1 + l2: the farthest an ankle is put from its hip (a straight knee is singular)


def leg_ik(X, Y, Z, l1, l2, side, up=(0.0, 0.0, 1.0)):
    """Joint angles (hip_flex, hip_abd, knee_flex, ankle_flex, ankle_inv) [n], rad, that put the
    ankle at (X, Y, Z) [n] m from the hip joint, in the pelvis' frame (X forward, Y left, Z up),
    with the foot's sole normal to ``up`` (its three components, each a number or [n], a unit
    vector in the pelvis' frame; the default: the sole parallel to the pelvis' XY plane, level for
    an upright pelvis). An ankle out of reach is put at REACH along the same direction."""
    norm = np.maximum(np.sqrt(X * X + Y * Y + Z * Z), 1e-9)
    d = np.clip(norm, 0.05, REACH * (l1 + l2))
    knee = np.arccos(np.clip((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0))
    vx, vz = -l2 * np.sin(knee), -l1 - l2 * np.cos(knee)  # the ankle in the thigh's frame (knee bent)
    X, Y, Z = X * d / norm, Y * d / norm, Z * d / norm
    roll = np.arcsin(np.clip(Y / np.abs(vz), -1.0, 1.0))  # abduction, as a rotation about +X
    flex = np.arctan2(Z, X) - np.arctan2(vz * np.cos(roll), vx)
    flex = (flex + np.pi) % (2 * np.pi) - np.pi
    # the ankle's two angles that turn the shin's frame to the sole's: u, ``up`` in the shin's frame
    # (R_shin = R_y(-flex) R_x(roll) R_y(knee)), must be R_y(-ankle_flex) R_x(-roll') e_z
    cf, sf, cr, sr, ck, sk = np.cos(flex), np.sin(flex), np.cos(roll), np.sin(roll), np.cos(knee), np.sin(knee)
    tz = cf * up[2] - sf * up[0]
    up_thigh = np.stack(np.broadcast_arrays(cf * up[0] + sf * up[2], cr * up[1] + sr * tz, cr * tz - sr * up[1]),
                        -1)  # R_x(roll)^T R_y(-flex)^T up
    u = np.stack([ck * up_thigh[..., 0] - sk * up_thigh[..., 2], up_thigh[..., 1],
                  sk * up_thigh[..., 0] + ck * up_thigh[..., 2]], -1)  # R_y(knee)^T
    sign = SIDE_SIGN[side]
    return flex, sign * roll, knee, -np.arctan2(u[..., 0], u[..., 2]), sign * np.arcsin(np.clip(u[..., 1], -1, 1))


def leg_ik_turned(X, Y, Z, turn, l1, l2, side):
    """leg_ik (the foot level with the pelvis) with the foot turned by ``turn`` [n] (rad, about the
    pelvis' +Z, to the left) from the pelvis' heading: the five angles [n] and hip_rot [n]. The leg
    is solved in a frame turned with the foot; the hip's three angles that give the same thigh come
    from its orientation R_z(turn) R_y(-flex) R_x(roll) = R_y(-flex') R_x(roll') R_z(rot') (the
    hip's joints in their order, hip_rot's sign as its axis); below the hip the leg is as solved."""
    c, s = np.cos(turn), np.sin(turn)
    flex, abd, knee, ankle_flex, ankle_inv = leg_ik(c * X + s * Y, c * Y - s * X, Z, l1, l2, side)
    sign = SIDE_SIGN[side]
    ca, sa, cb, sb = np.cos(-flex), np.sin(-flex), np.cos(sign * abd), np.sin(sign * abd)
    # the entries of R_z(turn) R_y(-flex) R_x(roll) that the decomposition needs
    r02, r22, r12 = c * sa * cb + s * sb, ca * cb, s * sa * cb - c * sb
    r10, r11 = s * ca, s * sa * sb + c * cb
    return (-np.arctan2(r02, r22), sign * np.arcsin(np.clip(-r12, -1, 1)), knee, ankle_flex, ankle_inv,
            -sign * np.arctan2(r10, r11))


def segments(ch, var):
    """(l1, l2, hip_y) [n] m for variants var [n]: thigh and shin lengths and the hip joints'
    distance from the pelvis' sagittal plane."""
    names = ch.body_names.index
    pos = np.asarray(ch.body_pos)[var]  # [n, nbody + 1, 3], world body first
    return (-pos[:, names("shin_l") + 1, 2], -pos[:, names("foot_l") + 1, 2], np.abs(pos[:, names("thigh_l") + 1, 1]))


def pelvis_and_feet(ch, device):
    """The pelvis', left and right foot's body numbers [3] (int32, on ``device``): the ``body``
    input of the stand's, the jump's, the postures' and the side steps' kernels."""
    return constant_array(tuple(ch.body_names.index(b) for b in ("pelvis", "foot_l", "foot_r")), device, int)


def columns(values, n):
    """[n, len(values)] float64: each of ``values`` (a number or [n]) as a column."""
    return np.stack([np.broadcast_to(np.asarray(v, float), n) for v in values], 1)


_TABLE = ("leg_table",)  # the memo's key for leg_table: keep() takes str names, never a tuple


def leg_table(state):
    """Each instance's body scale, thigh and shin lengths and hip joints' distance from the
    pelvis' sagittal plane (m) [n, 4] (segments), as a float32 Warp array on the state's
    device, for the stand's and the jump's kernels: kept in the state's memo while its rows
    stay the same."""
    dev = resolve_device(state.device)
    key, kept = (state.rows.tobytes(), dev), state.memo.get(_TABLE)
    if kept is None or kept[0] != key:
        ch = state.character
        var = np.arange(len(state.rows)) % ch.num_variants
        table = np.stack([ch.body_scale[var], *segments(ch, var)], 1).astype(np.float32)
        kept = state.memo[_TABLE] = (key, wp.array(table, dtype=float, device=dev))
    return kept[1]


def centre_of_mass(ch, x, var):
    """Centre of mass [n, 3] m of body poses x [n, nbody, 7] (forward_kinematics) of variants var [n]."""
    mass, ipos = ch.body_mass[var][:, 1:], ch.body_ipos[var][:, 1:]
    return (mass[..., None] * (x[..., :3] + qrot(x[..., 3:], ipos))).sum(1) / mass.sum(1)[:, None]


@in_turn_on_cuda
def swing_correction(pelvis, roll, ankle, hip_z, place, l1, l2, swing, ramp, pitch_share, device=None):
    """The correction [n, 2 (left, right), K, len(JOINTS)] (rad) of the swing leg's angles for its
    ankle planned at ``ankle`` [n, K, 4] (m: X, Y, Z from the hip joint of an upright pelvis, and
    the height above the ground) put ``place`` [n] m further left, at that height above the
    ground wherever the hip is (its height hip_z [n], m), for the pelvis (orientation ``pelvis``
    [n, 4], wxyz) tilted by its roll ``roll`` [n] (rad) and ``pitch_share`` of its pitch: the IK
    so, less the IK as planned, times ``ramp`` [n]; zero for the leg that does not swing (swing
    [n]: 0 left, 1 right, -1 none). l1, l2 [n]: segments (m). On ``device`` (Warp's default
    unless given), float32 (kernels/legs.py)."""
    dev, n, K = resolve_device(device), len(swing), np.shape(ankle)[1]
    f = lambda a, dtype=float: device_array(a, dev, dtype)  # noqa: E731
    out = wp.empty((n, 2, K, len(JOINTS)), dtype=float, device=dev)
    wp.launch(swing_correction_kernel, dim=(n, K), device=dev,
              inputs=[f(np.asarray(pelvis)[:, [1, 2, 3, 0]], wp.quat), f(roll), f(ankle), f(hip_z), f(place), f(l1),
                      f(l2), f(swing, int), f(ramp), float(pitch_share), REACH],
              outputs=[out])
    return out.numpy().astype(float)
