"""``jump``: a vertical jump in place with balance, a feedback movement (keys at every tick).

Crouch, hold, push off, fly, land, stand up. At every tick the legs are posed as in ``stand``
(stand.py): the pelvis upright and placed so that the whole body's centre of mass goes over the
feet (stand's law, kp and kd, about a point 1.5 cm ahead of the sole's middle, BALANCE_AT; its
damping, kd, on the root's velocity, and from the touch-down on, land_kd, on the CoM's, which the
trunk's lean and straightening in the landing do not move about), the legs solved in closed form
from where the feet are, the feet level; only the hips' height above the ankles follows the jump:
the leg shortened as a knee bent by ``depth`` at the bottom of the crouch, stretched to standing at
take-off (the extension fastest at take-off: a quarter cosine over ``push`` s), slightly bent in
the air, then bent by ``land`` and straightened again from the moment the feet touch. From 0.1 s
before the planned take-off, and whenever both feet are off the ground, the feet are sent where the
body can stop over them: their middle below the capture point (the CoM plus the root's horizontal
velocity times sqrt(h / g)), hip width apart. The trunk leans forward by half the knees' bend (so
that the pelvis goes back and the ankles need less dorsiflexion; chosen when their limit was 0.44
rad, now 0.61). The landing is found from the contacts: a foot that touches after both have left
the ground (or, if the body never leaves it, 0.1 s after the planned take-off). The arms are not
keyed: swinging them as the keyed jump did pitched the body back (docs/motions-log.md has what was
measured).

Its times (``crouch``, ``hold``, ``push``, and the law's own: the flight's and the landing's)
are at body scale 1: a body of scale s runs them s^(similar / 2) times as long, so that at the
default (similar 1) bodies of every size jump alike (dynamic similarity, as the walk plans its
gait; the nominal duration is that at scale 1). At the times as given (similar 0) a large body
is weaker for its weight (muscle torque s^3 against gravity's s^4) and pushed as fast: of 256
humanoids of scale U(0.85, 1.15) jumping from rest 88.3 % land and stand, every fall above
scale 1.05; made similar, all 256 (CPU); of 1,024 on an H200, 99.8 % against 88.8 %
(capability.py's jump; RESULTS.md, 2026-12-24). The landing's damping, land_kd (0.15 s), is above
the push's kd (0.1 s): with kd there too, a body that took off moving back (the second jump of
``jump_twice``) kept drifting back through its landing, past the heels; with it, 98.8 % of 1,024
land both jumps of ``jump_twice`` and stand, against 94.1 % (H200; docs/motions-log.md).
``jump_twice`` itself sets land_kd to 0.3 s: after 1 s of ``stand``, its heavy bodies still fell
back after the second landing at 0.15 (of 1,024, 99.6 % stand with 0.3 against 96.4 %); a single
jump keeps 0.15, which the jump sweep's edges favour (deep crouches and short pushes).

The keys are made in one Warp kernel on the simulation's device (kernels/jump.py, float32: the
state gathered there, its contacts included, the bodies and the CoM from
``wa.dynamics.body_motion_on_device``; the records of take-off and touch-down kept there), with the
stand's balance law and leg pose (kernels/stand.py), and handed to the spline fit as PackedKeys;
tests/test_library.py checks them against this law in float64 numpy (within 5e-5 rad). On an
H200, 8,192 humanoids jumping, then standing: 8.0 ms of host work per tick against 67.3 ms with
the numpy; the jump sweep (benchmarks/sweep.py, 16,384 variants) 2,244 variants / s against 546
(RESULTS.md, 2026-12-24).

Why not keys: the keyed jump this replaces (same parameters) did not leave the ground. At 1 rad
of crouch an upright pelvis over the feet needs about 0.5 rad of ankle dorsiflexion, more than
the ankle then had, so the feet tipped onto their heels; and a push of 0.15 s asked the knees
for about their vmax at take-off, where Hill's curve leaves them no force. docs/motions-log.md has
the numbers.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from warpanim._warp import device_array, resolve_device
from warpanim.conditions import All, Elapsed, Support
from warpanim.dynamics import body_motion_on_device
from warpanim.kernels.jump import JumpLaws, jump_keys_kernel
from warpanim.movement import ElementaryMovement, PackedKeys
from warpanim.params import Param

from .legs import REACH, leg_table, pelvis_and_feet
from .stand import LEGS, MID_FOOT

LEADS = 0.02 * np.arange(1, 6)  # s: each tick keys the jump this far ahead
LEAN = 0.5  # rad of trunk lean (spine_flex) per rad of the knees' bend
AIR = 0.3  # rad: the knee's bend in flight
ABSORB, RECOVER = 0.15, 0.75  # s from touch-down to the landing's deepest point, and back to standing
BALANCE_AT = np.array([0.065, 0.0, 0.0])  # m in the foot's frame: the CoM is kept over this point,
# 1.5 cm ahead of stand's middle of the sole (MID_FOOT): over the middle, most falls tipped back after landing


class Jump(ElementaryMovement):
    name = "jump"
    doc = ("Crouch to `depth`, hold, push off in `push` s, fly, land into `land` and stand up, balanced over the "
           "feet as `stand` is.")
    dofs = LEGS + ("spine_flex", "spine_bend")  # stand's
    params = (Param("depth", "float", (0.3, 1.6), 0.8, "rad", "knee flexion at the bottom of the crouch"),
              Param("crouch", "float", (0.2, 1.5), 0.45, "s", "time to crouch"),
              Param("hold", "float", (0.0, 1.0), 0.1, "s", "time at the bottom"),
              Param("push", "float", (0.08, 0.6), 0.25, "s", "push-off time: from the crouch to full extension "
                    "(shorter asks for more muscle speed)"),
              Param("land", "float", (0.2, 1.3), 0.7, "rad", "knee flexion that absorbs the landing"),
              Param("kp", "float", (0.0, 10.0), 0.5, "", "balance: CoM sent to -kp times its offset from the feet"),
              Param("kd", "float", (0.0, 2.0), 0.1, "s", "and to -kd times the root's velocity, until the touch-down"),
              Param("land_kd", "float", (0.0, 2.0), 0.15, "s", "from the touch-down on: to -land_kd times the CoM's "
                    "velocity"),
              Param("similar", "float", (0.0, 1.0), 1.0, "", "crouch, hold and push (and the landing's times) "
                    "are at body scale 1: a body of scale s takes s^(similar / 2) times as long (1: dynamically "
                    "similar; 0: as given)"))
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = All(Support("feet"), Elapsed(at_least=1.0, relative=True))
    feedback = True

    def __init__(self):
        # per device, bodies and support points: JumpLaws, the body numbers, the feet's columns, LEADS
        self._constants = {}

    def duration(self, params):
        return np.asarray(params["crouch"]) + np.asarray(params["hold"]) + np.asarray(params["push"]) + 1.2

    def keys(self, t, state, params):
        ch, n = state.character, len(state.rows)
        dev = resolve_device(state.device)  # the simulation's: the keys stay there
        x, com = body_motion_on_device(ch, state.on_device(), device=dev)
        var = np.arange(n) % ch.num_variants
        f = lambda a, dtype=float: device_array(a, dev, dtype)  # noqa: E731
        column = lambda k: np.broadcast_to(np.asarray(params[k], float), n)  # noqa: E731
        key = (dev, tuple(ch.body_names), tuple(ch.support_point_names))
        if key not in self._constants:
            laws = JumpLaws()
            laws.lean, laws.air, laws.absorb, laws.recover, laws.reach = LEAN, AIR, ABSORB, RECOVER, REACH
            laws.balance_at, laws.mid_foot = wp.vec3(*BALANCE_AT), wp.vec3(*MID_FOOT)
            self._constants[key] = (laws, f(ch.nq + ch.nv + ch.support_group("feet"), int), f(LEADS))
        laws, feet, leads = self._constants[key]
        keys = wp.empty((n, len(self.dofs), 2 * len(LEADS)), dtype=float, device=dev)
        wp.launch(jump_keys_kernel, dim=n, device=dev,
                  inputs=[state.on_device(), ch.nq, feet, x, com, pelvis_and_feet(ch, dev),
                          leg_table(state),
                          f(np.stack([column(k) for k in ("depth", "crouch", "hold", "push", "land")]
                                     + [ch.body_scale[var] ** (0.5 * column("similar"))], 1)),
                          f(np.stack([column(k) for k in ("kp", "kd", "land_kd")], 1)),
                          f(np.broadcast_to(t, n)), f(state.rows, int),
                          state.on_device("left", (), int), state.on_device("down", (), float), leads, laws],
                  outputs=[keys])
        return PackedKeys(self.dofs, keys)
