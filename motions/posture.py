"""Balanced postures: ``squat``, ``bow`` and ``weight_shift``, feedback movements (keys at every tick).

Each goes from standing to a pose in ``time`` s (a smoothstep), holds it ``hold`` s and comes
back in ``time`` s, balanced over the feet as ``stand`` is (stand.py): at every tick the pelvis
is sent so that the whole body's centre of mass goes to -(kp e + kd v) from its goal, e its
horizontal offset from there and v its velocity (the CoM's, where stand damps the root's: a
trunk that bows and straightens moves the CoM against the pelvis), and both legs are posed for
it in closed form from where the feet are, the feet level, the hips' rotations 0 (stand.py's HIP_ROT). The pose is
what changes:

* ``squat``: the knees bend by ``depth``, which lowers the hips (the ankles as far below them as
  the bend puts them, as the jump's crouch does), the pelvis pitches forward by 0.3 and the
  spine by 0.2 of the bend, and the arms reach forward (shoulder_flex 0.8 of it), so that the
  pelvis, sent back to keep the CoM over the feet, needs less of the ankles' dorsiflexion;
* ``bow``: the pelvis pitches forward about its hips by half of ``depth`` and the spine flexes by
  the other half, the head by 0.4 of it; the balance sends the hips back as the trunk goes
  forward;
* ``weight_shift``: the CoM's goal moves from the middle of the feet ``share`` of the way to the
  middle of one foot (``side`` +1 the left, -1 the right), the trunk upright; the legs' sideways
  lean follows from where the balance sends the pelvis.

They replace keyed versions (the same poses as keys for the joints, the legs held where the keys
put them), which toppled a standing humanoid: of 4 of body scale 0.9 to 1.1, each standing 1 s,
the movement at its defaults, then standing 2 s (CPU), none stayed up for any of the three;
docs/motions-log.md has the measurements, benchmarks/capability.py (``--only postures``) the
capability at scale.

The keys are made in one Warp kernel on the simulation's device (kernels/posture.py, float32),
from the state gathered there, and handed to the spline fit as PackedKeys; tests/test_library.py
checks them against the same law in float64 numpy (stand.py: ``balanced_pelvis``, ``legs``).
On an H100, 8,192 humanoids squatting, then standing: 2.9 ms of host work per tick (the
jump's 3.1 ms in the same call; benchmarks/scheduler.py --movement squat).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from warpanim._warp import constant_array, device_array, resolve_device
from warpanim.conditions import All, Elapsed, Support
from warpanim.dynamics import body_motion_on_device
from warpanim.kernels.posture import posture_keys_kernel
from warpanim.movement import ElementaryMovement, PackedKeys
from warpanim.params import Param

from .jump import LEADS
from .legs import REACH, columns, leg_table, pelvis_and_feet
from .stand import HIP_ROT, LEGS, MID_FOOT

EXTRA = {"neck": 8, "arms": 9}  # the columns of the kernel's p that the extra DOFs' targets are in


def balanced_keys(kernel, dofs, t, state, p, inputs=lambda dev: []):
    """PackedKeys for ``dofs`` made by one of the balanced movements' kernels (the postures', the
    side steps', the seat movements') on the state's device (the simulation's: the keys stay
    there), launched over its n instances as kernel(state, x, com, body, legs, p, t, *inputs(dev),
    leads, mid_foot, reach, keys): the state, its bodies' poses and CoM, the pelvis' and feet's
    body numbers, the leg table, p [n, P] the movement's columns, t [n] s since it began, then
    whatever else the kernel takes (made on dev), LEADS, MID_FOOT and REACH."""
    ch, n = state.character, len(state.rows)
    dev = resolve_device(state.device)
    x, com = body_motion_on_device(ch, state.on_device(), device=dev)
    keys = wp.empty((n, len(dofs), 2 * len(LEADS)), dtype=float, device=dev)
    wp.launch(kernel, dim=n, device=dev,
              inputs=[state.on_device(), x, com, pelvis_and_feet(ch, dev), leg_table(state), device_array(p, dev),
                      device_array(np.broadcast_to(t, n), dev), *inputs(dev), constant_array(tuple(LEADS), dev),
                      wp.vec3(*MID_FOOT), REACH],
              outputs=[keys])
    return PackedKeys(dofs, keys)


def balance(kd):
    """The balance law's gains, kp (0.5, as stand's) and kd (s) as given."""
    return (Param("kp", "float", (0.0, 10.0), 0.5, "", "balance: CoM sent to -kp times its offset from its goal"),
            Param("kd", "float", (0.0, 2.0), kd, "s", "and to -kd times its velocity"))


def timing(what, time_domain, time, longest, hold):
    """The time and hold parameters every posture has: ``time`` in ``time_domain``, hold up to ``longest`` (s)."""
    return (Param("time", "float", time_domain, time, "s", f"time to {what} (and to come back)"),
            Param("hold", "float", (0.0, longest), hold, "s", "time held"))


class Posture(ElementaryMovement):
    """A balanced posture (the module's docstring). A subclass names its parameters, its extra
    DOFs {dof: "neck" or "arms"} and ``target(params)``: the pose's {"bend", "pitch", "spine",
    "toward", "neck", "arms": [n] or a number}, each 0 unless given."""

    extra = {}
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = All(Support("feet"), Elapsed(at_least=1.0, relative=True))
    feedback = True

    def __init__(self):
        self.dofs = LEGS + ("spine_flex", "spine_bend") + HIP_ROT + tuple(self.extra)

    def duration(self, params):
        return 2 * np.asarray(params["time"]) + np.asarray(params["hold"])

    def target(self, params):
        raise NotImplementedError

    def keys(self, t, state, params):
        pose = self.target(params)
        p = columns([params[k] for k in ("time", "hold", "kp", "kd")]
                    + [pose.get(k, 0.0) for k in ("bend", "pitch", "spine", "toward", "neck", "arms")], len(state.rows))
        extra = tuple(EXTRA[c] for c in self.extra.values())
        return balanced_keys(posture_keys_kernel, self.dofs, t, state, p, lambda dev: [constant_array(extra, dev, int)])


class Squat(Posture):
    name = "squat"
    doc = ("Squat down with the knees bent to `depth` in `time` s, the trunk and arms forward, hold `hold` s, "
           "rise in `time` s; balanced over the feet as `stand` is.")
    params = (Param("depth", "float", (0.2, 1.8), 1.0, "rad", "knee flexion at the bottom"),
              *timing("go down", (0.3, 4.0), 1.0, 10.0, 0.5), *balance(0.4))
    extra = {"shoulder_flex_l": "arms", "shoulder_flex_r": "arms"}
    PITCH, SPINE, ARMS = 0.3, 0.2, 0.8  # of the knees' bend

    def target(self, params):
        d = np.asarray(params["depth"], float)
        return {"bend": d, "pitch": self.PITCH * d, "spine": self.SPINE * d, "arms": self.ARMS * d}


class Bow(Posture):
    name = "bow"
    doc = ("Bow: the trunk bent forward by `depth` (the pelvis about the hips and the spine, half each) in `time` s, "
           "held `hold` s, straightened in `time` s; balanced over the feet as `stand` is.")
    params = (Param("depth", "float", (0.1, 1.2), 0.6, "rad", "total forward bend of the trunk (shared by hips and "
                    "spine)"),
              *timing("bow", (0.3, 3.0), 0.8, 5.0, 0.4), *balance(0.4))
    extra = {"neck_flex": "neck"}
    NECK = 0.4  # of depth

    def target(self, params):
        d = np.asarray(params["depth"], float)
        return {"pitch": 0.5 * d, "spine": 0.5 * d, "neck": self.NECK * d}


class WeightShift(Posture):
    name = "weight_shift"
    doc = ("Shift the weight toward one foot (`side` +1 the left, -1 the right) in `time` s, `share` of the way from "
           "the middle of the feet to that foot's middle, hold `hold` s, come back in `time` s.")
    params = (Param("side", "float", (-1.0, 1.0), 1.0, "", "+1: toward the left foot, -1: toward the right one "
                    "(in between: part way)"),
              Param("share", "float", (0.0, 1.0), 0.8, "", "how far the CoM goes: the share of the way from the "
                    "middle of the feet to the middle of the foot"),
              *timing("shift", (0.3, 4.0), 0.8, 10.0, 0.5), *balance(0.5))

    def target(self, params):
        return {"toward": np.asarray(params["side"], float) * np.asarray(params["share"], float)}
