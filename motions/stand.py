"""``stand``: quiet stance with balance, a feedback movement (keys recomputed at every tick).

Ankle strategy: each tick the ankles are keyed to lean the body so that the centre of mass
moves back over the middle of the feet, from its offset and velocity (a PD law on the
inverted pendulum, in the character's heading frame): flexion for forward / backward,
inversion for sideways; the other leg and trunk DOFs are held at the standing pose. Gains:
``kp`` (rad per m of offset over the CoM height) and ``kd`` (s). Measured capability:
benchmarks/capability.py (RESULTS.md, "capability").
"""

from __future__ import annotations

import numpy as np

from warpanim.conditions import Elapsed, Support
from warpanim.dynamics import forward_kinematics
from warpanim.movement import ElementaryMovement
from warpanim.params import Param
from warpanim.rotations import heading, qrot

HELD = ("hip_flex_l", "hip_flex_r", "hip_abd_l", "hip_abd_r", "knee_flex_l", "knee_flex_r", "spine_flex",
        "spine_bend")
MID_FOOT = (0.05, 0.0, 0.0)  # m in the foot's frame: the middle of the sole, ahead of the ankle
LEAD = 0.04  # s: how far ahead of now each tick's key lies


class Stand(ElementaryMovement):
    name = "stand"
    doc = "Quiet stance for `time` s, balanced by the ankles (centre of mass kept over the middle of the feet)."
    dofs = ("ankle_flex_l", "ankle_flex_r", "ankle_inv_l", "ankle_inv_r") + HELD
    params = (Param("time", "float", (0.1, 3600.0), 5.0, "s", "how long to stand"),
              Param("kp", "float", (0.0, 10.0), 0.5, "rad", "lean per unit of CoM offset / CoM height"),
              Param("kd", "float", (0.0, 2.0), 0.1, "s", "lean per unit of CoM velocity / CoM height"))
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = Elapsed(at_least=1.0, relative=True)
    feedback = True

    def duration(self, params):
        return params["time"]

    def keys(self, t, state, params):
        ch = state.character
        n = len(state.q)
        q, qd = state.q.astype(float), state.qd.astype(float)
        x = forward_kinematics(ch, q).astype(float)  # [n, nbody, 7]
        var = np.arange(n) % ch.num_variants
        mass, ipos = ch.body_mass[var][:, 1:], ch.body_ipos[var][:, 1:]
        com = (mass[..., None] * (x[..., :3] + qrot(x[..., 3:], ipos))).sum(1) / mass.sum(1)[:, None]
        feet = [ch.body_names.index(b) for b in ("foot_l", "foot_r")]
        mid = np.mean([x[:, b, :3] + qrot(x[:, b, 3:], MID_FOOT) for b in feet], 0)
        yaw = heading(q[:, 3:7])
        cy, sy = np.cos(yaw), np.sin(yaw)
        in_heading = lambda v: (cy * v[:, 0] + sy * v[:, 1], -sy * v[:, 0] + cy * v[:, 1])  # noqa: E731
        ex, ey = in_heading(com[:, :2] - mid[:, :2])
        vx, vy = in_heading(qd[:, :2])
        h = np.maximum(com[:, 2] - mid[:, 2], 0.3)
        kp, kd = params["kp"], params["kd"]
        sag, lat = (kp * ex + kd * vx) / h, (kp * ey + kd * vy) / h
        T = np.full((n, 1), LEAD)
        out = {d: (T, np.zeros((n, 1))) for d in HELD}
        out.update(ankle_flex_l=(T, -sag[:, None]), ankle_flex_r=(T, -sag[:, None]),
                   ankle_inv_l=(T, lat[:, None]), ankle_inv_r=(T, -lat[:, None]))
        return out
