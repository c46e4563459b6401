"""Sideways steps: ``step_left`` and ``step_right``, feedback movements (keys at every tick).

A step of ``width`` m to one side in ``time`` s, balanced over the feet as ``stand`` is
(stand.py): at every tick the pelvis is sent so that the whole body's centre of mass goes to
-(kp e + kd v) from its goal, e its horizontal offset from there and v its velocity, and both
legs are posed for it in closed form, upright, the feet level, the hips' rotations 0 (stand.py's
HIP_ROT). In five parts, each a smoothstep
(``part_ends``: each swing takes 12 % of ``time``, at most 0.34 s; the weight's three moves the
rest, in the proportions 18 : 40 : 18; at the default time, 2.8 s, the parts take 18, 12, 40,
12 and 18 % of it):

1. the CoM's goal moves ``share`` of the way from between the feet onto the trailing foot (the
   right one in step_left);
2. the leading foot lifts (``lift`` m at the top, on a sine) and is set down ``width`` m to the
   side of where it stood;
3. the goal moves across onto the leading foot;
4. the trailing foot lifts and is set down ``width`` m to the side of where it stood;
5. the goal moves back between the feet;

and then ``settle`` s held there, for the CoM to come to rest (since 2026-12-24; a walk started
while it still swung fell more often: docs/motions-log.md, "Walking after a turn or a side step").

A foot that is not swinging is posed where it is, so that the legs do not push against each
other through the ground; while a foot swings the inverse dynamics leaves its contact out
(``swing``, ``lifted``). Through the step the hips are lowered as far as the leg farthest from
its foot needs to reach it (the pelvis over one foot, the feet width and hip width apart); with
straight legs the foot set down to the side did not reach the ground.

The step is quasi-static: the CoM is over a foot whenever the other swings. Its times follow from
that: to move the CoM d m in t s by a smoothstep asks for 6 d / t^2 of acceleration, which the feet
give only with the centre of pressure that much over omega^2 = g / h (11.4 / s^2) away from it,
inside the support; so a transfer across the feet (part 3: 0.36 m at the default width) takes about
1.1 s. At the default time (2.8 s) all of 8 humanoids of body scale 0.85 to 1.15 step both ways and
stand (CPU, stand 1 s before and 2 s after); at 2.0 s 1 of 8 did, with the parts at 25, 20, 25, 20
and 10 % of 1.6 s none. The swings are capped in time because a long one failed: at 5.8 s, with the
swings at 12 % (0.7 s) 7 of 8 stood, capped 8. benchmarks/capability.py (``--only postures``) has
the capability over the parameters' domains. They replace keyed versions (hip abduction and knee
bends as keys, with no weight shift), which toppled a standing humanoid: of 4 of body scale 0.9 to
1.1, none stayed up (docs/motions-log.md).

The keys are made in one Warp kernel on the simulation's device (kernels/side_step.py,
float32), from the state gathered there and the feet's places at the start kept there, and
handed to the spline fit as PackedKeys; tests/test_library.py checks them against the same
law in float64 numpy (stand.py: ``balanced_pelvis``, ``legs``).
On an H100, 8,192 humanoids stepping left, then standing: 5.2 ms of host work per tick (the
jump's 3.1 ms in the same call; benchmarks/scheduler.py --movement step_left).
"""

from __future__ import annotations

import numpy as np

from warpanim._warp import device_array
from warpanim.conditions import All, Elapsed, Support
from warpanim.kernels.side_step import side_step_keys_kernel
from warpanim.movement import ElementaryMovement
from warpanim.params import Param

from .legs import columns
from .posture import balance, balanced_keys
from .stand import HIP_ROT, LEGS

TRANSFERS = (0.18, 0.4, 0.18)  # parts 1, 3 and 5 take time less the swings in these proportions
SWING = 0.12, 0.34  # each swing (parts 2 and 4) takes this share of time, at most this long (s)


def part_ends(time, swing=SWING):
    """When parts 1 to 4 of a step of ``time`` [n] s end [n, 4] (s; the module's docstring), each
    swing taking ``swing`` (share of the time, at most s)."""
    time = np.asarray(time, float)
    swing = np.minimum(swing[0] * time, swing[1])
    rest = (time - 2 * swing) / sum(TRANSFERS)
    one = TRANSFERS[0] * rest
    return np.stack([one, one + swing, one + swing + TRANSFERS[1] * rest, one + 2 * swing + TRANSFERS[1] * rest], -1)


def swinging(t, ends, left_leads):
    """[n, 2] (the left foot, the right): which foot swings at t [n] s into a step whose parts
    end at ``ends`` [n, 4] s (parts 2 and 4), the left one leading where ``left_leads`` [n] (bool)."""
    t = np.asarray(t, float)
    leading = (t > ends[..., 0]) & (t < ends[..., 1])
    trailing = (t > ends[..., 2]) & (t < ends[..., 3])
    return np.stack([np.where(left_leads, leading, trailing), np.where(left_leads, trailing, leading)], -1)


def step_params(what):
    """The parameters after the first that a side step and a turn (turn.py) share: ``time`` of
    ``what``'s five parts, ``share``, ``lift``, ``settle`` and the balance's gains."""
    return (Param("time", "float", (2.4, 6.0), 2.8, "s", f"time of the {what}'s five parts"),
            Param("share", "float", (0.75, 0.95), 0.85, "", "how far the CoM goes onto each foot: the share of the "
                  "way from between the feet to its middle"),
            Param("lift", "float", (0.01, 0.08), 0.05, "m", "the swing foot's height at the top (at body scale 1)"),
            Param("settle", "float", (0.0, 3.0), 1.0, "s", "then held, the CoM's goal between the feet, for it to "
                  "come to rest there"),
            *balance(0.5))


class Steps(ElementaryMovement):
    """A movement in a side step's five parts, then ``settle`` s held (the module's docstring): a
    subclass names its kernel, the columns of its kernel's p before ``time`` (``head``), which
    foot leads (``left_leads``), its swings' share of the time (``swing_share``) and its record's
    shape; the kernel takes p = head, time, share, lift, kp, kd, the ends of parts 1 to 4."""

    dofs = LEGS + ("spine_flex", "spine_bend") + HIP_ROT
    swing = ("left_foot", "right_foot")
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = All(Support("feet"), Elapsed(at_least=1.0, relative=True))
    feedback = True
    kernel, swing_share, record = None, SWING, ()

    def head(self, params):
        raise NotImplementedError

    def left_leads(self, params):
        raise NotImplementedError

    def duration(self, params):
        return np.asarray(params["time"], float) + np.asarray(params["settle"], float)

    def keys(self, t, state, params):
        p = columns(self.head(params) + [params[k] for k in ("time", "share", "lift", "kp", "kd")]
                    + list(np.moveaxis(part_ends(params["time"], self.swing_share), -1, 0)), len(state.rows))
        return balanced_keys(self.kernel, self.dofs, t, state, p, lambda dev: [
            device_array(state.rows, dev, int), state.on_device("start", self.record, float)])

    def lifted(self, t, state, params):
        """[n, 2] (the left foot, the right): which foot swings now (parts 2 and 4)."""
        return swinging(t, part_ends(params["time"], self.swing_share), self.left_leads(params))


class SideStep(Steps):
    """A sideways step (the module's docstring); ``side`` +1 to the left, -1 to the right."""

    side = 1.0
    kernel, record = side_step_keys_kernel, (2, 2)

    def __init__(self):
        self.name = "step_left" if self.side > 0 else "step_right"
        self.doc = (f"Step `width` m to the {'left' if self.side > 0 else 'right'} in `time` s, balanced: the weight "
                    "onto the trailing foot, the leading foot out, the weight onto it, the trailing foot after it.")
        self.params = (Param("width", "float", (0.05, 0.35), 0.25, "m", "sideways distance"), *step_params("step"))

    def head(self, params):
        return [self.side, params["width"]]

    def left_leads(self, params):
        return self.side > 0


class StepLeft(SideStep):
    side = 1.0


class StepRight(SideStep):
    side = -1.0
