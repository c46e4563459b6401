"""``walk``: walking on flat ground with balance feedback, a feedback movement (keys at every tick).

At its start each instance gets the gait plan of gait.py for its stride and step time, in its
walk frame: facing the pelvis' heading at the start. The plan is made at body scale 1 for the
gait made similar to it (stride / s, step / sqrt(s) for body scale s) and played at the
instance's scale, times stretched by sqrt(s); so the standing and shifting before the first
step and the end after the last take sqrt(s) times their nominal time (within 0.15 s for
s in 0.85 ... 1.15). Plans are made many at once and cached per gait (stride / s and
step / sqrt(s) to 1e-4), so a crowd with one gait plans it once. The missing gaits are planned
in threads, each a share of them (GaitPlans.WORKERS: as many as the process has CPUs, at most
8); the plans are the same to the last bit however they are shared out. Each gait costs about
0.2 s of one CPU core (Warp's kernels on the CPU and numpy; on a GPU the kernels are the small
part; benchmarks/plan.py) and keeps about 0.35 MB (its rows and their stacked copy) for as
long as the library is loaded; a sweep over many thousand distinct gaits should round its
strides and step times. A walk of more than PLANNED steps plans PLANNED (or one more, to keep
left and right) and repeats the plan's cycle, steps 4 and 5, where the pendulum's start has
died out (the poses of steps 2-3 and 4-5 differ by at most 0.016 rad), before its last four
steps.

At every tick it keys the legs and the spine to the plan's poses LEADS ahead (past the
re-interpolation's preview of 80 ms; past its last key the ideal trajectory is at rest), and
corrects them from the state, in the spirit of SIMBICON. The plans start from the rest pose's
stance with the CoM where the walker's is over its feet along its heading (GaitPlans.get; in
steps of LEAD_STEP, so that a crowd of one gait makes a few plans, not one per walker):
``stand`` holds the CoM over the middle of the feet, 3 cm further forward than the rest pose
at scale 1 (4.7 cm after a ``turn``), and a plan from the rest pose's CoM had the walker's
clock read that lead as the body lagging behind its plan. A walk that starts from another pose
adds its start's offset from the rest pose, leaned as its plan's first pose is
(GaitPlans.lean), to the planned poses and eases it out over ``ease`` s (smoothstep; 0: keyed
from the plan at once, as before 2026-12-24). From the rest pose the offset is 0 and nothing
changes. After 1 s of ``stand`` 95.3 % of 1,024 variants walk 12 steps, against 6.5 % keyed
from the plan at once (benchmarks/capability.py --only stand_walk, H200; 98.9 % since the
weight shift's feedback below, H100; 99.6 % since the plans for the walker's lead and the
fore-aft feedback, H200). The corrections:

* lateral balance: the stance legs' hip_abd and ankle_inv turn together (the foot stays level),
  moving the pelvis sideways by ``-kd`` times the CoM's sideways velocity off the plan's, in the
  walk frame (m/s; the damping of ``stand``'s balance law). Over the weight shift before the first
  step both legs do, by -(SHIFT_KP e + SHIFT_KD v): e the CoM's sideways place from the right
  (first stance) foot less the plan's, v that velocity error. The plan's shift is made to start
  where the walker's CoM starts: it keeps its end (where the first swing begins) and is scaled
  about it by the walker's start over the plan's, and so is its velocity. Without the feedback
  the shift was played blind and was hypersensitive to the stance it started from: with the
  feet 1.7 cm closer than in the rest pose, 28 % of 64 walked (97 % with it), and right after a
  turn none (97 % with it and the turn's settle; docs/motions-log.md, "Walking after a turn or a
  side step"). After `stand` 0.3 / 1 / 3 s, 98.3 / 98.9 / 98.3 % of 1,024 walk 12 steps (71.4 /
  95.3 / 98.5 % without; H100); from the rest pose e starts at 0 (30 m: 99.7 % arrive, as
  without). A stance narrower or wider than the rest pose's keeps its legs' sideways offset
  (hip_abd, ankle_inv: the two legs' mean offset, the width part) until each leg's first swing,
  which eases it out; the rest of their offset, which leans both legs the same way (the pelvis'
  place over the feet), is eased out over ``ease`` with both feet down, as every other joint's
  (docs/motions-log.md, "Walking from a narrow stance", "Walking after a turn: the stance's lean
  eased");
* fore-aft balance over the weight shift before the first step: both legs' hip_flex and
  ankle_flex turn together (the feet stay flat, the trunk upright), moving the pelvis back by
  FORE_KP e + FORE_KD v: e the CoM's lead along the heading on the plan's, v that velocity's
  (the sideways shift's feedback in the other direction). Played blind, a walker that ``stand``
  left still swaying ran 7 cm ahead of its plan within 0.5 s, and its clock ran ahead with it;
  with the plan from its own lead and this feedback, 99.6 % of 256 walk 12 steps after a
  ``turn`` and 99.2 % after ``step_left``, against 93.4 and 94.9 % (CPU; docs/motions-log.md,
  "The plan from the walker's lead");
* the stance hip gives way to the pelvis' roll: in single support its hip_abd is keyed ``sway``
  times the roll (extrapolated at its rate to each key's time) further the way the pelvis rolls,
  a frontal-plane hip strategy: the upper body turning toward the fall (pelvis and trunk
  allowed to roll on) makes the ground push the CoM back, where holding it level turns it
  against the fall and the ground pushes the CoM out (SIMBICON's stance hip, which levels the
  torso in the world, lost pushes at every gain tried; docs/motions-log.md, "The stance hip gives
  way");
* lateral foot placement (SIMBICON's swing-hip law, its velocity term): the swing foot lands
  ``kf`` s times that velocity error farther out on the side the body drifts to (m, ramped in
  over the swing), and ``recover`` s more times the part of the error beyond RECOVER_FROM, which
  a push brings (in unpushed walks 99 % of the swings' ticks stay below 0.07 m/s, where a
  steeper slope throughout costs walks);
* the swing leg in the world (SIMBICON controls the swing hip in the world frame): its angles
  are solved (legs.py's closed-form IK) for its ankle where the plan puts it from the hip, so
  moved, at the plan's height above the ground, for the pelvis' roll and half its pitch
  (SWING_PITCH): otherwise a pelvis that rolls, as when a sideways push tilts the body over its
  stance foot, turns the swing leg with it, and the foot lands in under the body instead of out
  beyond it, or hangs short of the ground. (Against the swing hip's abduction turned by 0.3 and
  0.6 rad s/m and back by the pelvis' roll, which it replaces: of 256 walks pushed by 100 N,
  45.3 against 41.0 % upright; for the pelvis' whole tilt and yaw 47.3 %, but 4 of 256 walks
  fall within 20 s against none; CPU; docs/motions-log.md, "The swing leg in the world".)
* the swing's sideways correction held: once its swing ends, a leg keeps the correction of its
  hip_abd and ankle_inv (HELD), decaying with a time constant of SWING_HOLD (0.08 s). Before,
  the correction ended with the swing and the keys jumped back at the touch-down; a foot placed
  wide then yanked the pelvis over it and dropped it on the swing side (traced: the new stance
  hip adducting by 1 rad in 0.3 s). Its other joints' correction is not held: held, it
  shortened the steps, and slow gaits fell short of their distance. And the placement moves
  the swing foot at most CROSS_MAX (0.08 m times the body scale) toward the stance side: beyond
  that, a crossover sends the hip's adduction to its limit and the foot hangs off the ground.
  (Of 256 walks pushed with 100 N, 53.9 against 45.3 % upright; docs/motions-log.md, "The swing's
  correction held".)
* heading: the swing hip_rot turns the swing foot, as it swings, to land facing the walk's
  heading, and the stance hip_rot turns the pelvis toward the heading over the stance foot
  (each within HEADING_MAX rad), so that the heading's drift does not add up over the steps;
* arm swing: each shoulder_flex swings against the leg of its side, by ``arms`` times half the
  difference of the planned hip flexions, so that the arms take up part of the legs' angular
  momentum about the vertical, which the stance foot would otherwise have to hold by friction.
  Each arm's swing is scaled by the cosine of its shoulder's abduction (none beyond 90 deg): an
  arm raised to the side, as the wave raises it, is not swung (swung, the raised arm swept fore
  and aft overhead, and a wave 1.0 to 1.8 s into a walk left 64 to 98 % of 64 walkers up, against
  97 to 100 % now; docs/motions-log.md, "Walking and waving"). (So walk keys the shoulders'
  flexion: point, reach and raise_arms, which key it too, go after the walk, not beside it; wave
  and greet do not key it.)

Its plan runs on a clock of its own: each tick the clock advances at a rate of 1 - lag /
CLOCK_TAU (0.5 to 1.5), lag being how long (s) the CoM's progress along the heading trails the
plan's at that clock, less the stance feet's lead on the plan's footfalls (followed over the
single supports with a time constant of FOOTING_TAU). So a body that a landing has braked is
not sent on into a plan that has left it behind: its swing foot lands later, where the body can
still vault over it. The footfalls' lead is there because their small errors, a few mm a step,
add up: without it the clock slowed for a lag that no braking caused, trailed by MAX_LAG after
12 to 25 s of walking, and the plan, held to the movement's time, then ran on ahead of the
body (most falls of long walks came from there); it is followed slowly because one long step,
as after a forward push, is not a lag (followed at once, fewer forward pushes were survived).
The clock is at most MAX_LEAD ahead of the movement's time, so that a body pushed forward steps
sooner (held to the movement's time, 75 % of 32 survived a forward push of 100 N, against 91 %;
of 256 pushed walks, 35.9 against 41.0 %), and at most MAX_LAG behind it; after the last step it
runs at twice the rate, so that the walk still ends standing at its nominal duration.

A tick runs on the simulation's device, in two Warp kernels (kernels/walk.py, float32), from
the state gathered there (MovementState.on_device) and one launch's bodies and CoM
(``wa.dynamics.body_motion_on_device``): ``walk_tick_kernel`` computes what each instance needs
(the clock, the swing, the velocity error, the pelvis' roll and heading) from its walker record,
kept there from tick to tick (the plan, the heading, the parameters, the clock, the footing, the
held correction); ``walk_keys_kernel`` makes the keys from the plan's poses, gathered from its
tables (uploaded there once per new plans), and every correction above, and hands them to the
spline fit as PackedKeys. The host starts the walkers (their plans and records) and reads back
only the swing [n], for ``lifted``.

Its swing alternates: ``lifted`` names the plan's swing foot in each single support, so that
inverse dynamics leaves that foot's contact out (ElementaryMovement.swing). It ends one second
after the last step closes beside the other foot; follow it with ``stand``.

Measured capability: benchmarks/capability.py (RESULTS.md, "capability"); the plan's playback
with the lateral feedback alone: benchmarks/walk_plan.py --variants.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import warp as wp

from warpanim._warp import device_array, resolve_device
from warpanim.conditions import Elapsed, Support
from warpanim.dynamics import body_motion_on_device, centre_of_mass_velocity, forward_kinematics, set_down
from warpanim.kernels.walk import (WalkLaws, WalkPlans, Walkers, WalkTick, start_walkers_kernel, walk_keys_kernel,
                                   walk_tick_kernel)
from warpanim.movement import ElementaryMovement, PackedKeys
from warpanim.params import Param
from warpanim.rotations import heading
from warpanim.simulation import cpu_count

from .gait import DT, SHIFT, Plan, corrected, rates
from .legs import JOINTS, REACH, segments

ARM_DOFS = ("shoulder_flex_l", "shoulder_flex_r")
LEG_DOFS = tuple(f"{j}_{s}" for s in "lr" for j in ("hip_flex", "hip_abd", "hip_rot", "knee_flex", "knee_rot",
                                                     "ankle_flex", "ankle_inv"))
DOFS = LEG_DOFS + ("spine_flex", "spine_bend", "spine_rot")  # the plan's columns
LEADS = 0.02 * np.arange(1, 9)  # s: each tick keys the poses this far ahead
PLANNED = 10  # steps planned at most (kernels/walk.py: CYCLE, the first of the two repeated; TAIL, steps after them)
SETTLE = 0.3  # s standing at the start before the weight shift
END = 1.0  # s after the last step
HEADING_MAX = 0.25  # rad
CLOCK_TAU, MAX_LAG, MAX_LEAD = 0.2, 0.6, 0.15  # s: the walk's clock runs by 1 - lag / CLOCK_TAU, within
# MAX_LAG behind the movement's time and MAX_LEAD ahead of it
FOOTING_TAU = 2.0  # s: the stance foot's lead on the plan's footfalls is followed this slowly
RECOVER_FROM = 0.1  # m/s: the sideways velocity error beyond which foot placement steepens by ``recover``
SHIFT_KP, SHIFT_KD = 6.0, 0.3  # over the weight shift before the first step, the pelvis moved sideways by
# -(SHIFT_KP e + SHIFT_KD v): e the CoM's sideways place from the right foot against the plan's (m), v as kd's (s)
FORE_KP, FORE_KD = 3.0, 0.3  # over the weight shift before the first step, the pelvis moved back by
# FORE_KP e + FORE_KD v: e the CoM's lead on the plan's along the heading (m), v that velocity's (s)
SWING_RAMP = 0.3  # share of the single support over which the swing leg's correction ramps in
SWING_PITCH = 0.5  # share of the pelvis' pitch that the swing leg makes up for
SWING_HOLD = 0.08  # s: once its swing ends, the correction of a leg's HELD joints decays with this time constant
LEAD_STEP, LEAD_RANGE = 0.0025, (-0.03, 0.07)  # m at scale 1: plans for a CoM ahead of the rest pose's at the
# start (GaitPlans.get), in steps of LEAD_STEP within LEAD_RANGE
CROSS_MAX = 0.08  # m at body scale 1: the farthest foot placement moves a swing foot toward the stance side
HELD = np.array([j in ("hip_abd", "ankle_inv") for j in JOINTS], float)  # the joints whose correction is held
COLS = np.array([[DOFS.index(f"{j}_{s}") for j in JOINTS + ("hip_rot",)] for s in "lr"])  # each leg's, for the kernel
BODIES = ("foot_l", "foot_r", "thigh_l", "thigh_r")  # whose poses the tick reads
# kernels/walk.py's per-instance records (name, dtype, shape past the instance) and per-tick terms
WALKER_FIELDS = (("plan", int, ()), ("steps", int, ()), ("goal", float, ()), ("origin", wp.vec2, ()),
                 ("scale", float, ()), ("l1", float, ()), ("l2", float, ()), ("kd", float, ()), ("kf", float, ()),
                 ("recover", float, ()), ("sway", float, ()), ("arms", float, ()), ("clock", float, ()),
                 ("ticked", float, ()), ("footing", float, ()), ("held", float, (2, len(LEADS), len(JOINTS))),
                 ("ease", float, (len(DOFS),)), ("ease_s", float, ()), ("e0", float, ()))
TICK_FIELDS = (("grid", int, ("K",)), ("swing", int, ()), ("walking", int, ()), ("u", float, ()),
               ("lean", float, ()), ("fore", float, ()), ("roll", float, ()), ("roll_rate", float, ()),
               ("land", float, ()), ("turn", float, (2,)), ("pelvis", wp.quat, ()), ("hip_z", float, ()),
               ("place", float, ()), ("ramp", float, ()), ("decay", float, ()), ("stay", float, ("K", 2)),
               ("arm", float, (2,)))


class GaitPlans:
    """Plans by key, stacked for gathering: poses Q [plans, G, len(DOFS)] (rad, on the grid DT),
    the CoM's sideways velocity vy [plans, G] (m/s), forward progress from the start cx
    [plans, G] (m) and sideways place from the right ankle at the start shift [plans, G] (m), the ankles ankle [plans, G, 2 (left, right), 4] (m: X, Y, Z from the hip
    joint, the pelvis upright facing +X, and the ankle's height above the ground), and per plan
    t0, T, Tss (s), N (steps), half (m, a step's length), foot0 (m, the feet's middle ahead of
    the CoM at the start; step k's stance foot is k half steps beyond) and len (grid points). Plans are made at body scale 1 for the gait made similar to it (Froude:
    lengths / s, times / sqrt(s); at equal density the dynamics of a body scaled by s is that of
    the body at scale 1 on those scales), so their times and velocities are at scale 1."""

    CHUNK = 32  # plans made at once by one thread (memory: about 9 MB per plan, 2.3 GB for 8 threads)
    WORKERS = None  # threads planning at once; None: as many as this process has CPUs, at most 8

    def __init__(self):
        self.index, self.rows, self._tables, self._rests = {}, [], None, {}

    def tables(self, device):
        """The plans' tables as kernels/walk.py's WalkPlans on ``device``, uploaded again only
        when plans were added or the device changed."""
        key = (str(device), len(self.rows))
        if self._tables is None or self._tables[0] != key:
            P = WalkPlans()
            f = lambda v, dtype=float: device_array(v, device, dtype)  # noqa: E731
            P.Q, P.ankle, P.vy, P.cx, P.shift = f(self.Q), f(self.ankle), f(self.vy), f(self.cx), f(self.shift)
            P.t0, P.T, P.Tss, P.half, P.foot0 = f(self.t0), f(self.T), f(self.Tss), f(self.half), f(self.foot0)
            P.N, P.glen, P.dt = f(self.N, int), f(self.len, int), DT
            self._tables = (key, P)
        return self._tables[1]

    def get(self, ch, stride, step, steps, lead=None):
        """Plan numbers [n] for n instances of character ch (one variant per instance) walking
        ``steps`` [n] steps of ``stride`` [n] m and ``step`` [n] s, made similar to scale 1, from
        a start with their CoM ``lead`` [n] m ahead of their feet's middle (None: as in the rest
        pose); the lead is planned as its part beyond the rest pose's, at scale 1, in steps of
        LEAD_STEP within LEAD_RANGE."""
        s = np.asarray(ch.body_scale, float)[np.arange(len(stride)) % ch.num_variants]
        unit = ch.unscaled()  # at scale 1 (as loaded, not variant 0 scaled back)
        q0, _, rest_lead = self._rest(unit)
        extra = np.zeros(len(s)) if lead is None else np.clip(np.asarray(lead, float) / s - rest_lead, *LEAD_RANGE)
        keys = [(ch.source, ch.name, round(float(a), 4), round(float(b), 4), int(c), round(float(d) / LEAD_STEP))
                for a, b, c, d in zip(np.asarray(stride) / s, np.asarray(step) / np.sqrt(s), steps, extra)]
        # similar durations planned together pad less; a plan does not depend on the others made with it
        missing = sorted({k for k in keys if k not in self.index}, key=lambda k: (k[3] * k[4], k))
        if missing:
            cols = _qpos_columns(ch)
            # beyond 8 threads, or below 32 plans each, the GIL takes what more threads would gain
            # (benchmarks/plan.py)
            workers = min(self.WORKERS or planning_threads(), len(missing))
            size = min(-(-len(missing) // workers), self.CHUNK)
            parts = [missing[c:c + size] for c in range(0, len(missing), size)]
            with ThreadPoolExecutor(workers) as pool:  # numpy and Warp's launches release the GIL
                for part, rows in zip(parts, pool.map(lambda p: _plan_rows(unit, q0, cols, p), parts)):
                    for key, row in zip(part, rows):
                        self.index[key] = len(self.rows)
                        self.rows.append(row)
            G = max(len(r[0]) for r in self.rows)
            pad = lambda a: np.concatenate([a, np.repeat(a[-1:], G - len(a), 0)])  # noqa: E731
            self.Q = np.stack([pad(r[0]) for r in self.rows])
            self.vy = np.stack([pad(r[1]) for r in self.rows])
            self.cx = np.stack([pad(r[2]) for r in self.rows])
            self.t0, self.T, self.Tss, self.N, self.half, self.foot0 = (np.array([r[k] for r in self.rows])
                                                                        for k in range(3, 9))
            self.len = np.array([len(r[0]) for r in self.rows])
            self.ankle = np.stack([pad(r[9]) for r in self.rows])
            self.shift = np.stack([pad(r[10]) for r in self.rows])
        return np.array([self.index[k] for k in keys], int)

    def lean(self, ch, plan):
        """[n, len(DOFS)] rad or m: how far the first poses of plans ``plan`` [n] of character
        ch lean beyond those of plans from the rest pose's lead (0 for those)."""
        return self.Q[plan, 0] - self._rest(ch.unscaled())[1]

    def _rest(self, unit):
        """The rest pose q0 [nq] set down that plans start from, the first pose [len(DOFS)] of its
        plans (any gait's) and its CoM's lead on its feet's middle (m), for ``unit`` at scale 1."""
        key = (unit.source, unit.name)
        if key not in self._rests:
            q0 = set_down(unit, unit.rest_pose()[:1], 5e-4)[0]
            plan = Plan(unit, q0, 0.6, 0.55, 1, SETTLE)  # the first pose depends on neither gait nor correction
            self._rests[key] = (q0, plan.poses()[0, 0, _qpos_columns(unit)], plan.c0[0] - plan.feet[0, :2, 0].mean())
        return self._rests[key]


def planning_threads():
    """The threads GaitPlans plans in unless told (WORKERS): as many as this process has CPUs, at most 8."""
    return min(cpu_count(), 8)


def _plan_rows(unit, q0, cols, keys):
    """GaitPlans' rows for ``keys`` (ch.source, ch.name, stride, step, steps, lead / LEAD_STEP, at
    scale 1), planned together for the character ``unit`` at scale 1 standing at q0 [nq]; cols:
    the qpos columns of DOFS."""
    part = np.array([k[2:] for k in keys])
    plan, q = corrected(unit, q0, part[:, 0], part[:, 1], part[:, 2].astype(int), SETTLE, part[:, 3] * LEAD_STEP)
    m, G = q.shape[:2]
    qd = rates(q)[0].reshape(m * G, -1)
    vy = centre_of_mass_velocity(unit, q.reshape(m * G, -1), qd)[:, 1].reshape(m, G)
    ankle = _ankles(unit, q.reshape(m * G, -1)).reshape(m, G, 2, 4)
    rows = []
    for i, key in enumerate(keys):
        g = int(np.ceil(plan.end[i] / DT)) + 1
        rows.append((q[i, :g][:, cols].astype(np.float32), vy[i, :g].astype(np.float32),
                     (plan.com[i, :g, 0] - plan.com[i, 0, 0]).astype(np.float32), plan.t0, plan.T[i],
                     plan.Tss[i], plan.N[i], key[2] / 2, plan.feet[i, :2, 0].mean() - plan.com[i, 0, 0],
                     ankle[i, :g].astype(np.float32),
                     (plan.com[i, :g, 1] - plan.feet[i, 1, 1]).astype(np.float32)))
    return rows


def planned_steps(steps):
    """Steps to plan [n] for walks of ``steps`` [n]: all of them up to PLANNED + 1, else PLANNED
    or PLANNED + 1, whichever has the parity of ``steps``."""
    steps = np.asarray(steps, int)
    return np.where(steps <= PLANNED + 1, steps, PLANNED + steps % 2)


class Walk(ElementaryMovement):
    name = "walk"
    doc = ("Walk `steps` steps on flat ground, `stride` m per two steps, `step` s each, left foot first, with "
           "lateral balance, foot placement, the stance hip giving way to the pelvis' roll, heading feedback and "
           "arm swing; ends standing, feet side by side.")
    dofs = DOFS + ARM_DOFS
    params = (Param("steps", "int", (1, 10000), 8, "", "steps to take (the last one closes beside the other foot)"),
              Param("stride", "float", (0.2, 1.0), 0.6, "m", "length of a gait cycle (two steps)"),
              Param("step", "float", (0.4, 0.8), 0.55, "s", "time of one step"),
              Param("kd", "float", (0.0, 1.0), 0.3, "s", "lateral balance: pelvis moved by -kd times the CoM's "
                    "sideways velocity off the plan"),
              Param("kf", "float", (0.0, 1.0), 0.39, "s", "foot placement: swing foot moved sideways by kf times the "
                    "CoM's sideways velocity off the plan"),
              Param("recover", "float", (0.0, 2.0), 0.78, "s", "push recovery: swing foot moved sideways by recover "
                    f"times the part of that velocity beyond {RECOVER_FROM:g} m/s, on top of kf"),
              Param("sway", "float", (0.0, 1.0), 0.3, "", "stance hip: gives way to sway times the pelvis' roll "
                    "in single support (0: holds its keyed abduction against the roll)"),
              Param("arms", "float", (0.0, 2.0), 1.5, "", "arm swing: shoulder flexion against the leg of its side, "
                    "times half the difference of the hip flexions and the cosine of its abduction (a raised "
                    "arm is not swung)"),
              Param("ease", "float", (0.0, 5.0), 1.5, "s", "the keys go from the pose the walk starts in (after a "
                    "`stand`, say) to the plan's over this time (0: keyed from the plan at once)"))
    swing = ("left_foot", "right_foot")
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = Elapsed(at_least=1.0, relative=True)
    feedback = True

    def __init__(self):
        self.plans, self._constants = GaitPlans(), {}

    def duration(self, params):
        return SETTLE + SHIFT + np.asarray(params["steps"]) * np.asarray(params["step"]) + END

    def keys(self, t, state, params):
        n, dev = len(state.rows), resolve_device(state.device)  # the simulation's: the keys stay there
        x, com = body_motion_on_device(state.character, state.on_device(), device=dev)
        if np.all(t == 0):  # the start (the scheduler starts instances apart from the ticks of running ones)
            feet = x.numpy()[:, [state.ch.body_names.index(f) for f in ("foot_l", "foot_r")], :2].astype(float)
            self._start(state, params, com.numpy()[:, :2].astype(float), feet)
        times = device_array(np.broadcast_to(t, n), dev)
        tick, walkers, rows = self._tick(times, state, x, com)
        keys = wp.empty((n, len(DOFS) + len(ARM_DOFS), 2 * len(LEADS)), dtype=float, device=dev)
        _, leads, cols, held = self._device_constants(dev, state.ch)
        wp.launch(walk_keys_kernel, dim=(n, len(LEADS)), device=dev,
                  inputs=[self.plans.tables(dev), walkers, tick, rows, times, leads, cols, held, SWING_PITCH, REACH],
                  outputs=[keys])
        state.keep("swing", tick.swing.numpy())  # for lifted, which the scheduler asks next
        return PackedKeys(DOFS + ARM_DOFS, keys)

    def _start(self, state, params, com, feet):
        """The walker records of state's instances, starting with their CoM at com [n, 2] and
        their feet at feet [n, 2 (left, right), 2] (m, world XY): their plans (for their CoM's
        lead on the feet's middle), the heading (their pelvis'), the CoM's sideways place from the
        right foot, and their parameters."""
        ch, chv, n = state.ch, state.character, len(state.rows)
        var = state.rows % ch.num_variants
        steps = np.asarray(params["steps"], int)
        goal = heading(state.q[:, 3:7])
        fwd, left = np.stack([np.cos(goal), np.sin(goal)], 1), np.stack([-np.sin(goal), np.cos(goal)], 1)
        lead = np.sum(fwd * (com - feet.mean(1)), 1)
        plan = self.plans.get(chv, params["stride"], params["step"], planned_steps(steps), lead)
        l1, l2, _ = segments(ch, var)
        e0 = np.sum(left * (com - feet[:, 1]), 1)  # from the right foot, toward the walk frame's left
        real = np.stack([goal, com[:, 0], com[:, 1], ch.body_scale[var], l1, l2]
                        + [np.broadcast_to(np.asarray(params[k], float), n) for k in ("kd", "kf", "recover", "sway",
                                                                                     "arms", "ease")] + [e0], 1)
        dev = resolve_device(state.device)
        qcols = _qpos_columns(ch)
        wp.launch(start_walkers_kernel, dim=n, device=dev,
                  inputs=[device_array(state.rows, dev, int), device_array(plan, dev, int), device_array(steps, dev, int),
                          device_array(real, dev), state.on_device(), device_array(qcols, dev, int),
                          device_array(ch.rest_pose()[0, qcols] + self.plans.lean(chv, plan), dev),
                          self._walkers(state)])

    def _device_constants(self, dev, ch):
        """The walk's constants as kernels/walk.py's WalkLaws for character ch, and LEADS, COLS and
        HELD as Warp arrays on device ``dev``: made once per device and character's bodies and DOFs."""
        key = (dev, tuple(ch.body_names), tuple(ch.dof_names))
        if key not in self._constants:
            laws = WalkLaws()
            laws.clock_tau, laws.max_lag, laws.max_lead, laws.footing_tau = CLOCK_TAU, MAX_LAG, MAX_LEAD, FOOTING_TAU
            laws.recover_from, laws.cross_max, laws.heading_max = RECOVER_FROM, CROSS_MAX, HEADING_MAX
            laws.swing_ramp, laws.swing_hold, laws.shift_kp, laws.shift_kd = SWING_RAMP, SWING_HOLD, SHIFT_KP, SHIFT_KD
            laws.fore_kp, laws.fore_kd = FORE_KP, FORE_KD
            laws.foot_l, laws.foot_r, laws.thigh_l, laws.thigh_r = (ch.body_names.index(b) for b in BODIES)
            laws.abd_l, laws.abd_r = ch.qpos_column("shoulder_abd_l"), ch.qpos_column("shoulder_abd_r")
            self._constants[key] = (laws, device_array(LEADS, dev), device_array(COLS, dev, int), device_array(HELD, dev))
        return self._constants[key]

    def _walkers(self, state):
        """The walker records (kernels/walk.py, Walkers) of every instance, kept on the device."""
        w = Walkers()
        for name, dtype, shape in WALKER_FIELDS:
            setattr(w, name, state.on_device(name, shape, dtype))
        return w

    def _tick(self, t, state, x, com):
        """walk_tick_kernel for state's instances at times t [n] (s since their walk started; a Warp array),
        their bodies' poses x [n, nbody, 7] and CoM com [n, 6] (Warp arrays, as
        dynamics.body_motion_on_device gives them): the WalkTick, the walker records and the rows
        (Warp arrays on the state's device); the clock, ticked and footing advanced."""
        ch, n, K = state.ch, len(state.rows), len(LEADS)
        dev = resolve_device(state.device)
        walkers, P = self._walkers(state), self.plans.tables(dev)
        tick = WalkTick()
        for name, dtype, shape in TICK_FIELDS:
            setattr(tick, name, wp.empty((n,) + tuple(K if d == "K" else d for d in shape), dtype=dtype, device=dev))
        laws, leads, _, _ = self._device_constants(dev, ch)
        rows = device_array(state.rows, dev, int)
        wp.launch(walk_tick_kernel, dim=n, device=dev,
                  inputs=[P, walkers, laws, rows, t, state.on_device(), ch.nq, x, com, leads, tick])
        return tick, walkers, rows

    def lifted(self, t, state, params):
        swing = state.kept("swing")  # as keys found it this tick
        return np.stack([swing == 0, swing == 1], 1)


def _ankles(ch, q):
    """Ankles [n, 2 (left, right), 4] of poses q [n, nq] (the pelvis upright, facing +X): X, Y,
    Z from the hip joint and the height above the ground (m)."""
    x = forward_kinematics(ch, q)
    ankle, hip = (np.stack([x[:, ch.body_names.index(f"{b}_{s}"), :3] for s in "lr"], 1).astype(float)
                  for b in ("foot", "thigh"))
    return np.concatenate([ankle - hip, ankle[..., 2:]], -1)


def _qpos_columns(ch):
    """The qpos columns [len(DOFS)] of the plan's DOFs in character ch."""
    return [ch.qpos_column(d) for d in DOFS]
