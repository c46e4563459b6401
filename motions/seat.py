"""Sitting down on a seat and standing up from it: ``sit_down`` and ``stand_up``, feedback
movements (keys at every tick) on ``stand``'s balance law and leg pose (stand.py), as the
postures are (posture.py).

The seat is a contact box of the scene behind the character, its top `height` m above the
ground (0.44 m: about knee height), its front edge about 0.1 m (times the body scale) behind the
ankles, as a chair stands behind a person about to sit (docs/motions-log.md).

* ``sit_down`` squats, balanced over the feet, until the hips are just above the seat (the
  pelvis pitched forward, the spine flexed and the arms reaching forward on the way, the CoM's
  goal moved `back` behind the middle of the feet), then, over `settle` s, lowers them onto it
  (once the seat has touched, no further than 1 cm below where it touched while it touches, 3 cm
  while it does not) while the trunk comes up
  to the seated pose and the balance fades out (the pelvis asked where it is): the weight goes
  onto the seat.
* ``stand_up`` leans forward from where it sits (the pelvis pitched by `pitch`, the spine by
  `spine`, the arms reaching forward by `arms`, in `lean` s, and the pitch further if need be),
  the pelvis held on the seat and the feet set down below the hips sideways (they slide in
  while they carry little), until the CoM, led by 0.8 s of its velocity, is over the middle of
  the feet: then it rises as a squat comes up, in `time` s, the balance fading in over the
  first 30 % of it and the lean held as long, the hips kept back far enough over the feet for
  the shins' lean that the ankles' dorsiflexion (35 degrees at most) allows.

Both read the seat's contact, the CoM and the pose they start from in the state; their keys are
made in Warp kernels on the simulation's device (kernels/seat.py), each instance's record (the
hips' height when the seat touched; the pose stand_up began in, when it rose) kept there.
tests/test_library.py checks them against the same laws in float64 numpy and in simulation;
benchmarks/capability.py (``--only seat``) measures them over a crowd.
"""

from __future__ import annotations

import numpy as np

from warpanim._warp import constant_array, device_array
from warpanim.conditions import All, Elapsed, Support
from warpanim.kernels.seat import sit_down_keys_kernel, stand_up_keys_kernel
from warpanim.movement import ElementaryMovement
from warpanim.params import Param

from .legs import columns
from .posture import balance, balanced_keys
from .stand import HIP_ROT, LEGS

ARMS = ("shoulder_flex_l", "shoulder_flex_r")


class Seat(ElementaryMovement):
    """sit_down or stand_up (the module's docstring): a subclass names its kernel, its ``p``
    columns (parameter names), its record's shape and what else its kernel takes."""

    dofs = LEGS + ("spine_flex", "spine_bend") + HIP_ROT + ARMS
    # fallen (the upper body touches the seat or the ground) or still not done at 3 x its time: failed
    intermediate = All(Support("upper_body", present=False), Elapsed(at_most=3.0, relative=True))
    feedback = True
    kernel, columns, record = None, (), ()

    def extra(self, ch, dev):
        raise NotImplementedError

    def keys(self, t, state, params):
        p = columns([params[k] for k in self.columns], len(state.rows))
        return balanced_keys(self.kernel, self.dofs, t, state, p, lambda dev: [
            device_array(state.rows, dev, int), state.on_device("record", self.record, float),
            self.extra(state.character, dev)])


class SitDown(Seat):
    name = "sit_down"
    doc = ("Sit down on a seat `height` m high behind: squat, balanced over the feet, to just above it in `time` s, "
           "then let the weight onto it in `settle` s, the trunk up.")
    params = (Param("height", "float", (0.3, 0.6), 0.44, "m", "the seat's height above the ground"),
              Param("time", "float", (0.8, 4.0), 1.8, "s", "time to squat down to just above the seat"),
              Param("settle", "float", (0.2, 2.0), 0.6, "s", "time to let the weight onto the seat"),
              Param("pitch", "float", (0.0, 1.0), 0.65, "rad", "the pelvis' forward pitch at the bottom of the squat"),
              Param("spine", "float", (0.0, 1.0), 0.45, "rad", "spine flexion at the bottom of the squat"),
              Param("arms", "float", (0.0, 1.6), 1.2, "rad", "shoulder flexion (the arms forward) at the bottom"),
              Param("back", "float", (0.0, 0.12), 0.06, "m", "how far behind the middle of the feet the CoM's goal "
                    "is by the bottom of the squat, to sit back onto the seat (at body scale 1)"),
              *balance(0.4))
    initial = Support("feet")
    final = All(Support("seat"), Support("feet"), Elapsed(at_least=1.0, relative=True))
    kernel = sit_down_keys_kernel
    columns = ("time", "settle", "kp", "kd", "pitch", "spine", "arms", "height", "back")

    def duration(self, params):
        return np.asarray(params["time"], float) + np.asarray(params["settle"], float)

    def extra(self, ch, dev):  # the seat group's support points' columns of the state
        return constant_array(tuple(int(ch.nq + ch.nv + k) for k in ch.support_group("seat")), dev, int)


class StandUp(Seat):
    name = "stand_up"
    doc = ("Stand up from a seat: lean forward in `lean` s until the weight is over the feet, then rise in `time` s, "
           "balanced over the feet.")
    params = (Param("pitch", "float", (0.3, 1.0), 0.7, "rad", "the pelvis' forward pitch to lean to (and up to 60 % "
                    "further if the CoM is not over the feet by then)"),
              Param("spine", "float", (0.0, 1.0), 0.4, "rad", "spine flexion to lean to"),
              Param("arms", "float", (0.0, 1.6), 1.0, "rad", "shoulder flexion (the arms reaching forward) to lean to"),
              Param("lean", "float", (0.3, 2.0), 0.8, "s", "time to lean forward"),
              Param("time", "float", (0.6, 4.0), 1.5, "s", "time to rise"),
              *balance(0.4))
    initial = Support("seat")
    final = All(Support("feet"), Support("body", present=False), Elapsed(at_least=1.0, relative=True))
    kernel = stand_up_keys_kernel
    columns = ("lean", "time", "kp", "kd", "pitch", "spine", "arms")
    record = (6,)

    def duration(self, params):
        return np.asarray(params["lean"], float) + np.asarray(params["time"], float)

    def extra(self, ch, dev):  # the columns of q of spine_flex and shoulder_flex_l
        return constant_array(tuple(ch.qpos_column(d) for d in ("spine_flex", ARMS[0])), dev, int)
