"""``turn``: turning in place, a feedback movement (keys at every tick).

A turn by ``angle`` rad (to the left; negative: to the right) in ``time`` s, in the five parts
of a side step (side_step.py's ``part_ends``, each swing taking 25 % of the time, at most 0.6 s),
balanced over the feet as ``stand`` is:

1. the CoM's goal moves ``share`` of the way from between the feet onto the trailing foot (the
   right one in a turn to the left);
2. the leading foot lifts (``lift`` m at the top, on a sine) and is set down turned by the angle
   about the middle of the ankles where they stood, turning as much itself;
3. the goal moves across onto the leading foot, and the pelvis turns half the angle;
4. the trailing foot lifts and is set down turned by the angle about that middle;
5. the goal moves back between the feet, and the pelvis turns the other half;

and then ``settle`` s held there, for the CoM to come to rest between the feet (a walk started
while it still swung fell; docs/motions-log.md, "Walking after a turn or a side step").

The pelvis turns (a smoothstep in each of parts 3 and 5) while both feet are down, so that no
single foot has to hold the turn by friction. The legs are posed in closed form for it
(stand.py's balance law; the hips lowered as a side step of no width lowers them), each foot
level and facing its own heading through its hip's three angles (kernels/legs.py:
``leg_ik_turned``): the stance foot's as it stands, the swing foot's as it turns. At the end the
feet and the pelvis face the angle further round, the feet where they stood turned about their
middle. The hips' rotation range (45 deg) bounds the angle: the leading foot is turned the whole
angle from the pelvis before the pelvis follows.

Swings of side_step.py's length (12 % of the time, at most 0.34 s) turned the swing foot so fast
that it landed turned further than asked, and the stance foot slipped round: 64 humanoids turned
by 0.5 rad ended facing 0.14 rad (sd 0.11) further round; with these, -0.003 rad (sd 0.04; CPU;
docs/motions-log.md). Of 1,024 humanoids of body scale 0.85 to 1.15 (H100, `stand` 1 s before and 2 s
after), 100 % stand at the defaults and 99.7 % over the domains, facing the angle asked within
0.032 rad on average (0.041 before the settle; benchmarks/capability.py --only postures
--postures turn). It replaces a keyed turn (hip_rot, hip_flex and knee_flex as keys, the weight
never shifted), after which 41.6 % stood; the keyed version is benchmarks/keyed/turn.toml, the
peer in capability.py's postures section. From rest, with no ``stand`` before, 38 of 8,192 small
bodies fell (the stance foot spun round in the last part; before the settle). With the settle,
96.9 % of 64 walk right after a turn (CPU), against none without it and without the walk's
weight-shift feedback. At 8,192 humanoids its keys cost the host 8.2 ms per tick of 10 ms (H100;
benchmarks/scheduler.py --movement turn; the jump's 3.2 ms in the same call). The keys are made
in one Warp kernel on the simulation's device (kernels/turn.py, float32);
tests/test_library.py checks them against the same law in float64 numpy.
"""

from __future__ import annotations

import numpy as np

from warpanim.kernels.turn import turn_keys_kernel
from warpanim.params import Param

from .side_step import Steps, step_params

SWING = 0.25, 0.6  # each swing takes this share of time, at most this long (s): side_step.py's 0.12 and 0.34 s
# turned the swing foot too fast; it landed turned 0.15 rad too far on average (docs/motions-log.md)


class Turn(Steps):
    """Turning in place (the module's docstring)."""

    name = "turn"
    doc = ("Turn in place by `angle` (positive: to the left) in `time` s, balanced: the weight onto the trailing "
           "foot, the leading foot set down turned, the weight onto it, the trailing foot turned after it.")
    params = (Param("angle", "float", (-0.75, 0.75), 0.5, "rad", "heading change, to the left (negative: to the "
                    "right), within the hips' rotation range (chain turns for more)"), *step_params("turn"))
    kernel, swing_share, record = turn_keys_kernel, SWING, (3, 3)

    def head(self, params):
        return [params["angle"]]

    def left_leads(self, params):
        return np.asarray(params["angle"], float) >= 0
