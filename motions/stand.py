"""``stand``: quiet stance with balance, a feedback movement (keys recomputed at every tick).

Each tick it decides where the pelvis should be and poses both legs for it from where the feet
are, so that the two legs never push against each other through the ground:

* balance: the centre of mass should move to ``-(kp e + kd v)`` from the middle of the feet, e
  its horizontal offset from there (m) and v the root's horizontal velocity (m/s), both in
  world axes; so the pelvis is sent by the difference, upright, facing its heading, as high as
  the legs reach (REACH of their length: straight knees, as in standing);
* posture: the hips, knees and ankles are solved in closed form (motions/legs.py) for the
  ankles where they are and the feet level; the spine is held straight and the hips' rotations at 0
  (HIP_ROT: a walk leaves them turned).

The keys are made in one Warp kernel on the simulation's device (kernels/stand.py, float32; the
state gathered there, the bodies and the CoM from ``wa.dynamics.body_motion_on_device``) and
handed to the spline fit as PackedKeys; the jump's kernel (kernels/jump.py) shares its balance
law and leg pose. ``balanced_pelvis`` and ``legs`` below are the same law and IK in numpy, the
float64 reference tests/test_library.py checks the stand's kernel (within 2e-5 rad) and the
jump's (within 5e-5 rad) against. On an H200, 8,192 humanoids standing: 6.2 ms of host work per tick against 136.6 ms
with the numpy (benchmarks/scheduler.py --movement stand; RESULTS.md).

Measured capability: benchmarks/capability.py (RESULTS.md, "capability"). Against the ankle
strategy it replaces (legs and spine held at the standing pose, the ankles keyed to lean the
body by -(kp e + kd v) / h), 128 humanoids, every joint perturbed by N(0, sigma) and set down on
the ground, CPU, upright after 6 s: 99.2 % against 94.5 % at sigma 0.02 rad, 89.1 % against
64.1 % at 0.05 rad (100 % and 89.8 % since the step integrates the muscles' force-velocity
damping implicitly, kernels/step.py). Tried there and not kept: the pelvis lower (the ankles
0.98 and 0.99 of the reach below the hips: 86 % and 95 % at 0.02 rad), kp 0.25 and 1, kd 0.05
and 0.2 (no better than 0.5 and 0.1), the CoM velocity from the kinematics instead of the root's (no better), the feet
kept level for the pelvis' actual tilt (unstable: a flat foot's ankle then tilts the body on).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from warpanim._warp import resolve_device
from warpanim.conditions import Elapsed, Support
from warpanim.dynamics import body_motion_on_device
from warpanim.kernels.stand import stand_keys_kernel
from warpanim.movement import ElementaryMovement, PackedKeys
from warpanim.params import Param
from warpanim.rotations import heading, qrot

from .legs import (JOINTS, REACH, SIDE_SIGN, centre_of_mass, columns, leg_ik, leg_table, pelvis_and_feet,
                   segments)

LEGS = tuple(f"{j}_{s}" for s in "lr" for j in JOINTS)
HIP_ROT = ("hip_rot_l", "hip_rot_r")  # keyed 0 by stand, the postures and the side steps, as the legs' closed form
# (legs.py) takes them: a walk turns them for its heading and leaves them turned (docs/motions-log.md, "After a walk");
# the jump leaves them as it finds them (0 after stand)
MID_FOOT = np.array([0.05, 0.0, 0.0])  # m in the foot's frame (body scale 1): the middle of the sole
LEAD = 0.04  # s: how far ahead of now each tick's key lies


class Stand(ElementaryMovement):
    name = "stand"
    doc = "Quiet stance for `time` s, balanced: the pelvis kept over the feet, the legs posed from where the feet are."
    dofs = LEGS + ("spine_flex", "spine_bend") + HIP_ROT
    params = (Param("time", "float", (0.1, 3600.0), 5.0, "s", "how long to stand"),
              Param("kp", "float", (0.0, 10.0), 0.5, "", "CoM sent to -kp times its offset from the middle of the feet"),
              Param("kd", "float", (0.0, 2.0), 0.1, "s", "and to -kd times its velocity"))
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = Elapsed(at_least=1.0, relative=True)
    feedback = True

    def duration(self, params):
        return params["time"]

    def keys(self, t, state, params):
        ch, n = state.character, len(state.rows)
        dev = resolve_device(state.device)  # the simulation's: the keys stay there
        x, com = body_motion_on_device(ch, state.on_device(), device=dev)
        gains = columns([params["kp"], params["kd"]], n)
        keys = wp.empty((n, len(self.dofs), 2), dtype=float, device=dev)
        wp.launch(stand_keys_kernel, dim=n, device=dev,
                  inputs=[state.on_device(), ch.nq, x, com, pelvis_and_feet(ch, dev), leg_table(state),
                          wp.array(gains.astype(np.float32), dtype=float, device=dev), wp.vec3(*MID_FOOT), LEAD, REACH],
                  outputs=[keys])
        return PackedKeys(self.dofs, keys)


def balanced_pelvis(ch, x, v, var, kp, kd, ref=MID_FOOT, toward=0.0):
    """Where the pelvis should be [n, 2] (world XY, m) for body poses x [n, nbody, 7] and
    velocities v [n, :2] (m/s; stand passes the root's, jump the CoM's once landed): moved so
    that the whole body's CoM goes to -(kp e + kd v) from the middle of the feet's points ref (m
    in the foot's frame at body scale 1; the middle of the sole unless told), or ``toward`` [n]
    of the way from there to the left foot's point (-1: the right one's), e its offset from there."""
    scale, toward = ch.body_scale[var], np.asarray(toward, float)[..., None]
    left, right = (x[:, b, :3] + qrot(x[:, b, 3:], ref * scale[:, None])
                   for b in (ch.body_names.index("foot_l"), ch.body_names.index("foot_r")))
    e = centre_of_mass(ch, x, var)[:, :2] - ((0.5 + 0.5 * toward) * left + (0.5 - 0.5 * toward) * right)[:, :2]
    goal = -(np.asarray(kp)[:, None] * e + np.asarray(kd)[:, None] * v[:, :2])
    return x[:, ch.body_names.index("pelvis"), :2] + goal - e


def legs(ch, x, q, var, pelvis, height, ankles=None, where=None, pitch=0.0):
    """Leg angles {dof: [n] or [n, K]} (rad) for the pelvis at XY pelvis [n, 2] facing its
    heading, upright or pitched forward about its hips by ``pitch`` [n] (or [n, K]; rad), the
    ankles height [n] (or [n, K], one pose per column) m below the hips and, in XY, where the feet
    are (or, for the rows ``where`` [n] (bool) is set, at ``ankles`` [n, 2, 2]: world XY of the
    left and right ankle), the feet level."""
    height = np.asarray(height, float)
    col = (slice(None),) + (None,) * (height.ndim - 1)  # [n] -> broadcast against height
    l1, l2, hip_y = segments(ch, var)
    yaw = heading(q[:, 3:7])
    fwd, left = np.stack([np.cos(yaw), np.sin(yaw)], 1), np.stack([-np.sin(yaw), np.cos(yaw)], 1)
    out = {}
    for k, s in enumerate("lr"):
        foot = x[:, ch.body_names.index(f"foot_{s}"), :2]
        if where is not None:
            foot = np.where(np.asarray(where)[:, None], ankles[:, k], foot)
        d = foot - (pelvis + (SIDE_SIGN[s] * hip_y)[:, None] * left)
        ahead, c, sn = (d * fwd).sum(1)[col], np.cos(pitch), np.sin(pitch)
        angles = leg_ik(c * ahead + sn * height, (d * left).sum(1)[col], sn * ahead - c * height, l1[col], l2[col], s,
                        (-sn, 0.0, c))
        out.update({f"{j}_{s}": a for j, a in zip(JOINTS, angles)})
    return out
