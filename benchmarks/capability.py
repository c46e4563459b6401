"""Measured capability of the built-in humanoid with the motion library (issue 5's table).

    python benchmarks/capability.py [--device cuda:0] [--instances 1024]
        [--only stance,walk,push,stand_walk,jump,postures,library,seat,compliance]
        [--sigma 0.02,0.05] [--forces 0,25,50,100,200,350,500,700] [--postures squat,bow,...] [--no-peer]
        (parts of the runs, as for a device call each; on an H200 the stance at one sigma took 141 to 216 s,
        the walk without its peer 351 s, the pushes at four forces 106 to 148 s, the jumps 310 s, the postures
        211 s and the side steps 54 s; on an H100 the walk with its peer 399 s, the seat 138 s, the turn and the
        library 258 s)
        [--explicit-contact]  (the contact's normal damping explicit: ContactParams.implicit_damping off, as before 2026-12-18)

* stance: N humanoids, every joint DOF perturbed by N(0, sigma) rad at rest for each sigma of
  --sigma (0.02, 0.05), set down on the ground (wa.dynamics.set_down: the root moved so that the
  lowest support point, a foot's, is 0.5 mm deep, as in quiet standing: no foot starts inside
  the ground), run the library's
  ``stand`` for --stance-s (60) s; the share upright (pelvis above 0.75 m times the body scale, not failed) after each
  time. Peer in the same run: the standing pose held by keys alone.
* walk: N variants, stride U(0.4, 0.8) m per two steps, step time U(0.45, 0.65) s, body scale
  U(0.85, 1.15), set down on the ground, the library's walk_steps (``walk`` with balance and
  heading feedback for enough steps to pass --distance (30) m, then ``stand``), toward +x: the
  share that get 30 m ahead upright, and how far they get (median, 10th percentile, least).
  Peer in the same run: the key-only gait movements (walk_start, walk_cycle, walk_stop).
* push: during a walk of 12 steps, in its third gait cycle (steps 4 and 5), a 0.2 s push at
  the torso's CoM, 8 directions x 4 gait phases x forces 0 ... 700 N (0 N: the walk without a
  push, the baseline): the share upright 3 s after the push starts, and per direction the
  largest force whose pushes all instances survive, and the largest that at least half survive;
  the share upright by body scale too (thirds of 0.85 ... 1.15: a push moves a light body more);
  and where each push left the body at its end: the capture point's place from the stance
  ankle and the CoM's speed (medians per direction), against the sole and the leg that must
  catch it.
* stand_walk: N walk variants (as in walk) stand first, 0.3, 1 or 3 s of ``stand`` (its CoM over
  the middle of the feet, where the walk's plans start with it over the ankles, in the rest
  pose), then walk 12 steps with walk_steps: the share done and upright. Peer in the same run:
  the walk keyed from its plan at once (its ``ease`` 0). And the same walk right after 1 s of
  ``stand`` and one of WALK_AFTER (``step_left``, ``step_right``, ``turn``) at its defaults.
* jump: N humanoids of body scale U(0.85, 1.15), set down on the ground, the library's ``jump``
  at its defaults from the rest pose, after 2 s and after 4 s of ``stand``, and ``jump_twice``
  from the rest pose; each then ``stand`` for 3 s: the share upright at the end with no
  condition failed, the share that flew (both feet off the ground for 50 ms or more per
  jump, the pelvis 3 cm or more above its start), and the share that did both. Peer in the
  same run: the same with the jump's balance off (its kp, kd and land_kd 0).
* postures: N humanoids of body scale U(0.85, 1.15), set down on the ground, ``stand`` 1 s, then
  ``squat``, ``bow``, ``weight_shift`` (balanced, motions/posture.py), ``greet`` (its bow one),
  ``step_left`` or ``step_right`` (balanced, motions/side_step.py), ``turn`` (balanced,
  motions/turn.py), then ``stand`` 2 s: the share
  upright at the end with no condition failed, at the defaults and with every parameter but the
  balance's gains drawn uniformly over its domain (and of those, the draws with their time in the
  lowest third of its domain); for ``turn``, also how far from the angle asked the upright ones
  face at the end, over the domains. Peer in the same run: their keyed
  versions (benchmarks/keyed/: the same poses as keys, the legs held where the keys put them) at
  the defaults.
* library: every library movement but NOT_STANDING, as the postures (N humanoids, ``stand`` 1 s,
  the movement at its defaults, ``stand`` 2 s): the share upright at the end with no condition
  failed. No peer: the keyed versions are the postures'.
* seat: N humanoids of body scale U(0.85, 1.15), each set down with its ankles U(0.10, 0.14) m
  times its scale in front of a seat (a box SEAT_HEIGHTS m high, its front edge at x = -0.1 m):
  ``stand`` 0.5 s, ``sit_down`` (told the seat's height), ``stand_up``, ``stand`` 2 s: the share
  that sat (the seat touched and sit_down done), that got up (stand_up done) and that ended
  upright with no condition failed; and ``sit_stand_walk`` (sit_down, stand_up, stand 2 s, walk
  6 steps, stand 2 s) on the 0.44 m seat: the share done and upright. Peer in the same run: the
  keyed sit_down and stand_up (benchmarks/keyed/), which the balanced ones replaced.
* compliance: over every step of every instance of the stance, walk, push, jump, posture, library and seat runs (accumulated on
  the device, Simulation.outcomes): the highest strain (at most 1, so no muscle pulls more than
  StrainF * VFC) and the fastest strain change in one step as a share of its rise / fall rate
  (at most 1: StrainSpd).
Prints the tables, writes a plot per plotted section, benchmarks/capability_<section>_<device>_<UTC
time>.png (matplotlib, when installed; named by the run, so that each RESULTS.md entry keeps its
own), and appends to benchmarks/RESULTS.md. Targets: 100 % standing at 60 s, >= 99 % walking,
>= 95 % push survival.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import time

import numpy as np
import warp as wp

import warpanim as wa
from warpanim._warp import resolve_device
from warpanim.simulation import cpu_count
from warpanim.compound import CompoundMovement
from warpanim.dynamics import centre_of_mass, centre_of_mass_velocity, forward_kinematics, set_down
from warpanim.motions import library
from warpanim.motions.gait import G, SHIFT
from warpanim.motions.legs import segments
from warpanim.motions.walk import SETTLE
from warpanim.rotations import heading
from warpanim.scheduler import DONE, ENDED

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402

UPRIGHT_Z = 0.75  # m, pelvis height of an upright humanoid at body scale 1 (standing: 0.93 m), times its scale
DIRECTIONS = 8
PHASES = 4
FORCES = (0.0, 25.0, 50.0, 100.0, 200.0, 350.0, 500.0, 700.0)  # N, for 0.2 s
TARGET_N = 350.0  # N: the push (SIMBICON's published figure), plotted and made an example of
PUSH_S, AFTER_S = 0.2, 3.0
# s: the scheduler's tick in every run (--tick), by default the one the scheduler picks for more than 256
# instances of a movement with feedback, 10 ms
TICK = wa.scheduler.FEEDBACK_TICK
SCALE_BINS = (0.85, 0.95, 1.05, 1.15)  # body scales of the push survival by scale (the walks' range in thirds)
STANDING_DEPTH = 5e-4  # m: how deep the lowest foot point of a standing humanoid sinks into the ground
WALK_T0 = SETTLE + SHIFT  # s from the walk's start to its first step, at body scale 1
CONTACT = wa.ContactParams()  # the scene's contact (main: --explicit-contact)


def upright(sim):
    scale = np.asarray(sim.ch.body_scale)[np.arange(sim.n) % sim.ch.num_variants]
    return (sim.q[:, 2] > UPRIGHT_Z * scale) & (sim.status == 0)


class Compliance:
    """Highest strain and fastest strain change (share of its rise / fall rate) of any muscle,
    over every step of every instance of the simulations it sees (their outcomes, accumulated
    on the device)."""

    def __init__(self):
        self.worst, self.worst_rate, self.steps = 0.0, 0.0, 0

    def see(self, sim):
        o = sim.outcomes()
        self.worst = max(self.worst, float(o["muscle_peak"].max()))
        self.worst_rate = max(self.worst_rate, float(o["strain_rate_peak"].max()))
        self.steps += sim.n * sim.steps


def perturbed(ch, n, sigma, seed=0):
    """n rest poses with every joint perturbed by N(0, sigma) rad, set down on the ground."""
    q = np.repeat(ch.rest_pose(), n, 0)
    q[:, 7:] += np.random.default_rng(seed).normal(0.0, sigma, (n, ch.nq - 7))
    q[:, 7:] = np.clip(q[:, 7:], ch.dof_range[6:, 0], ch.dof_range[6:, 1])
    return set_down(ch, q, STANDING_DEPTH)


def stance(ch, n, seconds, sigma, dev, feedback, comp=None):
    sim = wa.Simulation(ch, n, device=dev, outcomes=comp is not None, contact=CONTACT)
    sim.set_state(perturbed(ch, n, sigma), np.zeros((n, ch.nv)))
    rest, stand = ch.rest_pose()[0], library()["stand"]
    for k, name in enumerate(ch.dof_names[6:], 6):
        if not feedback or name not in stand.dofs:
            sim.set_keys(name, [0.5], np.full((n, 1), rest[ch.qpos_column(k)]))
    sched = wa.Scheduler(sim, stand, params={"time": float(seconds)}, tick=TICK) if feedback else None
    share, t0 = [], time.perf_counter()
    for s in range(int(seconds)):
        sched.run(duration=1.0) if sched else sim.step(int(round(1.0 / sim.dt)))
        share.append(float(upright(sim).mean()))
        if (s + 1) % 10 == 0:
            print(f"  stance sigma {sigma:g} ({'stand' if feedback else 'keys'}): {s + 1} s simulated, "
                  f"{time.perf_counter() - t0:.0f} s wall, {100 * share[-1]:.1f} % upright", flush=True)
    if comp is not None:
        comp.see(sim)
    return np.array(share)


def walk_variants(n, dev, seed=1, outcomes=False):
    """A simulation of n walk variants set down on the ground at rest, and their (stride, step
    time, body scale) [n] from the seed."""
    rng = np.random.default_rng(seed)
    stride, step, scale = rng.uniform(0.4, 0.8, n), rng.uniform(0.45, 0.65, n), rng.uniform(0.85, 1.15, n)
    ch = wa.load_character("humanoid").with_variants(body_scale=scale)
    sim = wa.Simulation(ch, n, device=dev, outcomes=outcomes, contact=CONTACT)
    sim.set_state(set_down(ch, ch.rest_pose(), STANDING_DEPTH), np.zeros((n, ch.nv)))
    return sim, (stride, step, scale)


def walk_setup(n, dev, steps, seed=1, outcomes=False, keys_only=False, tick=None):
    """Simulation and scheduler of n walk variants (stride, step time, body scale from the seed),
    set down on the ground, walking ``steps(stride)`` steps: the library's walk_steps (walk, then
    stand), or (keys_only) its key-only gait movements: walk_start, walk_cycle repeated, walk_stop;
    the scheduler ticks every ``tick`` s (None: TICK)."""
    lib, tick = library(), TICK if tick is None else tick
    sim, (stride, step, scale) = walk_variants(n, dev, seed, outcomes)
    if keys_only:
        cycles = int(np.ceil(steps(stride).max() / 2))
        parts = [lib["walk_start"]] + [lib["walk_cycle"]] * cycles + [lib["walk_stop"]]
        labels = ["walk_start"] + ["walk_cycle"] + [f"walk_cycle#{k}" for k in range(2, cycles + 1)] + ["walk_stop"]
        gait = CompoundMovement("walk_keys", [parts], merge={p: [f"{lab}.{p}" for lab in labels] for p in ("stride", "step")})
        # walk_cycle's stride is one step's length, at least 0.3 m
        return sim, wa.Scheduler(sim, gait, params={"stride": np.maximum(stride / 2, 0.3), "step": step}, tick=tick), \
            (stride, step, scale)
    params = {"steps": steps(stride), "stride": stride, "step": step}
    return sim, wa.Scheduler(sim, lib["walk_steps"], params=params, tick=tick), (stride, step, scale)


def walk(n, dev, distance, comp=None, keys_only=False):
    """Whether each of n variants got ``distance`` m ahead upright, how far it got (m), and its
    speed made similar to body scale 1 (stride / 2 / step / sqrt(scale), m/s)."""
    steps = lambda stride: np.ceil(distance / (stride / 2)).astype(int) + 2  # noqa: E731 (the last step closes)
    sim, sched, (stride, step, scale) = walk_setup(n, dev, steps, outcomes=comp is not None, keys_only=keys_only)
    x0, best, t0 = sim.q[:, 0].copy(), np.zeros(n), time.perf_counter()
    arrived = np.zeros(n, bool)
    while sched.running.any():
        sched.run(duration=1.0)
        d, up = sim.q[:, 0] - x0, upright(sim)
        arrived |= up & (d >= distance)
        best = np.maximum(best, np.where(up, d, best))
        if int(sim.time) % 10 == 0:
            print(f"  walk{' (keys only)' if keys_only else ''}: {sim.time:.0f} s simulated, "
                  f"{time.perf_counter() - t0:.0f} s wall, {100 * arrived.mean():.1f} % arrived, "
                  f"{100 * sched.running.mean():.1f} % walking", flush=True)
    if comp is not None:
        comp.see(sim)
    return arrived, best, stride / 2 / step / np.sqrt(scale)


STAND_WALK_S = (0.3, 1.0, 3.0)  # s of stand before the walk
WALK_AFTER = ("step_left", "step_right", "turn")  # movements a walk starts right after (at their defaults)


def stand_walk(n, dev, before, ease, comp=None, seed=1, after=None):
    """Whether each of n walk variants (walk_variants', from the seed) ends upright with no
    condition failed after ``before`` s of stand (and then the library movement ``after`` at its
    defaults, if given), then walk_steps of 12 steps with the walk's ``ease`` (s)."""
    lib = library()
    sim, (stride, step, _) = walk_variants(n, dev, seed, comp is not None)
    params = {"stand.time": before, "walk_steps.steps": 12, "walk_steps.stride": stride, "walk_steps.step": step,
              "walk_steps.walk.ease": ease}
    parts = [lib["stand"]] + ([lib[after]] if after else []) + [lib["walk_steps"]]
    sched = wa.Scheduler(sim, CompoundMovement("stand_walk", [parts]), params=params, tick=TICK)
    sched.run()
    if comp is not None:
        comp.see(sim)
    return upright(sim) & (np.asarray(sched.status) == DONE)


def push_start(scale, step, phase):
    """When each walk is pushed (s after its start) [n]: at gait phase ``phase`` [n] (of PHASES per
    cycle, 0 the start of the left swing) in its third gait cycle (steps 4 and 5), for body scale
    ``scale`` [n] and step time ``step`` [n] (s); the walk's start takes sqrt(scale) times WALK_T0."""
    return WALK_T0 * np.sqrt(scale) + (4 + 2 * phase / PHASES) * step


def push(n_phase, dev, force, comp=None):
    """Share [DIRECTIONS, PHASES] upright AFTER_S after a push of force (N) during the walk
    (walk_steps of 12 steps), in the third of its gait cycles (steps 4 and 5); the share
    upright [len(SCALE_BINS) - 1] by body scale; and where each push left the body, at its end
    (capture(); for 0 N at the time it would have ended) [DIRECTIONS, 3]: the medians of
    the capture point's lead on the stance ankle and its distance beyond that ankle toward the
    stance foot's side (m), and the CoM's speed (m/s), all made similar to body scale 1."""
    n = DIRECTIONS * PHASES * n_phase
    sim, sched, (_, step, scale) = walk_setup(n, dev, lambda stride: np.full(len(stride), 12), outcomes=comp is not None)
    d = np.repeat(np.arange(DIRECTIONS), PHASES * n_phase)
    ph = np.tile(np.repeat(np.arange(PHASES), n_phase), DIRECTIONS)
    ang = 2 * np.pi * d / DIRECTIONS
    start = push_start(scale, step, ph)
    if force > 0:
        sim.push("torso", force * np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1), start, PUSH_S)
    ended, seen, left = np.full((n, 3), np.nan), np.zeros(n, bool), start + PUSH_S
    # each push's end, to the scheduler's tick: run in whole ticks, as one run would tick (a tick
    # off that grid changes the runs)
    sched.run(duration=TICK * np.floor(left.min() / TICK))
    while not seen.all():
        now = ~seen & (sim.time >= left - 1e-9)
        if now.any():
            ended[now], seen[now] = capture(sim, scale)[now], True
        else:
            sched.run(duration=TICK)
    sched.run(duration=float(start.max() + AFTER_S - sim.time))
    if comp is not None:
        comp.see(sim)
    ok = upright(sim)
    third = np.digitize(scale, SCALE_BINS[1:-1])
    by_scale = [ok[third == k].mean() for k in range(len(SCALE_BINS) - 1)]
    return (np.array([[ok[(d == i) & (ph == j)].mean() for j in range(PHASES)] for i in range(DIRECTIONS)]), by_scale,
            np.array([np.median(ended[d == i], 0) for i in range(DIRECTIONS)]))


def capture(sim, scale):
    """Where each walker is [n, 3]: its capture point (the CoM plus its velocity over omega =
    sqrt(g / CoM height), on the ground) ahead of the stance ankle (the lower one) along +x and
    beyond it toward the stance foot's side, over the body scale ``scale`` [n] (m at scale 1),
    and its CoM's speed over sqrt(scale) (m/s at scale 1)."""
    ch, q, qd = sim.ch, sim.q.astype(float), sim.qd.astype(float)
    com, v = centre_of_mass(ch, q).astype(float), centre_of_mass_velocity(ch, q, qd).astype(float)
    point = com[:, :2] + v[:, :2] / np.sqrt(G / com[:, 2:3])
    feet = forward_kinematics(ch, q).astype(float)[:, [ch.body_names.index(f"foot_{s}") for s in "lr"], :3]
    right = feet[:, 1, 2] < feet[:, 0, 2]
    rel = point - feet[np.arange(len(q)), right.astype(int), :2]
    return np.stack([rel[:, 0] / scale, np.where(right, -1.0, 1.0) * rel[:, 1] / scale,
                     np.hypot(v[:, 0], v[:, 1]) / np.sqrt(scale)], 1)


JUMP_STARTS = (("from rest", 0.0, False), ("after 2 s of stand", 2.0, False), ("after 4 s of stand", 4.0, False),
               ("jump_twice from rest", 0.0, True))  # (label, s of stand before, two jumps)
AFTER_JUMP_S = 3.0  # s of stand after the jump


def jump(n, dev, before, twice, balance=True, comp=None, seed=2):
    """Whether each of n humanoids (body scale U(0.85, 1.15) from the seed) is upright, with no
    condition failed, after ``before`` s of stand (0: from the rest pose), the library's jump (or
    jump_twice; balance False: the jump's kp, kd and land_kd 0) and AFTER_JUMP_S s of stand; and whether it
    flew (both feet off the ground for 50 ms or more per jump, the pelvis 3 cm or more above its start)."""
    lib = library()
    ch = wa.load_character("humanoid").with_variants(body_scale=np.random.default_rng(seed).uniform(0.85, 1.15, n))
    sim = wa.Simulation(ch, n, device=dev, outcomes=comp is not None, contact=CONTACT)
    sim.set_state(set_down(ch, ch.rest_pose(), STANDING_DEPTH), np.zeros((n, ch.nv)))
    parts = ([lib["stand"]] if before else []) + [lib["jump_twice" if twice else "jump"], lib["stand"]]
    after = "stand#2" if before else "stand"
    params = {f"{after}.time": AFTER_JUMP_S} | ({"stand.time": before} if before else {})
    if not balance:
        params |= {f"{'jump_twice.jumps' if twice else 'jump'}.{k}": 0.0 for k in ("kp", "kd", "land_kd")}
    sched = wa.Scheduler(sim, CompoundMovement("jump_capability", [parts]), params=params, tick=TICK)
    feet, z0 = ch.support_group("feet"), sim.q[:, 2].copy()
    air, top = np.zeros(n), z0.copy()
    while sched.running.any():
        sched.run(duration=TICK)
        air += TICK * ~sim.support[:, feet].any(1)
        top = np.maximum(top, sim.q[:, 2])
    if comp is not None:
        comp.see(sim)
    return upright(sim) & (np.asarray(sched.status) == DONE), (air >= 0.05 * (1 + twice)) & (top - z0 >= 0.03)


POSTURES = ("squat", "bow", "weight_shift", "greet", "step_left", "step_right", "turn")  # balanced
# (motions/posture.py, motions/side_step.py, motions/turn.py; greet's bow is one)
NOT_STANDING = ("stand", "sit_down", "stand_up", "sit_stand_walk", "collapse", "go_limp")  # the library section
# leaves these out: stand is the stance section's, the seat movements the seat section's; the others end on the
# ground by design
KEYED = pathlib.Path(__file__).with_name("keyed")  # their keyed versions, the peer (greet has none)
GAINS = ("kp", "kd")  # the balance law's, left at their defaults in the draws


def posture(n, dev, name, draw, keyed=False, comp=None, seed=3, keep=None):
    """Whether each of n humanoids (body scale U(0.85, 1.15) from the seed) is upright with no
    condition failed after 1 s of stand, the movement ``name`` (keyed: its keyed version in KEYED)
    and 2 s of stand; its parameters at their defaults, or (draw) each but GAINS uniform over its
    domain; and whether its time was in the lowest third of its domain [n] (None at the defaults).
    ``keep`` (a dict), if given, gets the simulation ("sim") and the parameters ("params")."""
    lib, rng = library(), np.random.default_rng(seed)
    ch = wa.load_character("humanoid").with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    sim = wa.Simulation(ch, n, device=dev, outcomes=comp is not None, contact=CONTACT)
    sim.set_state(set_down(ch, ch.rest_pose(), STANDING_DEPTH), np.zeros((n, ch.nv)))
    m = wa.load_movement(KEYED / f"{name}.toml") if keyed else lib[name]
    params = {"stand.time": 1.0, "stand#2.time": 2.0}
    if draw:
        params |= {f"{name}.{p.name}": rng.uniform(*p.domain, n) for p in m.params if p.name not in GAINS}
    sched = wa.Scheduler(sim, CompoundMovement("posture", [[lib["stand"], m, lib["stand"]]]), params=params, tick=TICK)
    sched.run()
    if comp is not None:
        comp.see(sim)
    if keep is not None:
        keep.update(sim=sim, params=params)
    fast = None
    if draw:
        lo, hi = m.param_dict["time"].domain
        fast = params[f"{name}.time"] < lo + (hi - lo) / 3
    return upright(sim) & (np.asarray(sched.status) == DONE), fast


SEAT_HEIGHTS = (0.40, 0.44, 0.48)  # m: the seats of the seat section
SEAT_GAP = (0.10, 0.14)  # m at body scale 1: the seat's front edge behind the ankles


def seat(n, dev, height, compound=False, keyed=False, comp=None, seed=4):
    """Whether each of n humanoids (body scale and gap from the seed) in front of a seat ``height``
    m high sat (the seat touched, sit_down done), got up (stand_up done) and ended upright with no
    condition failed, after stand 0.5 s, sit_down, stand_up and stand 2 s (compound: the library's
    sit_stand_walk; keyed: the keyed sit_down and stand_up of KEYED, each humanoid set down where
    they were made to sit, its heels 0.25 m in front of the seat, at the origin)."""
    lib, rng = library(), np.random.default_rng(seed)
    scale = rng.uniform(0.85, 1.15, n)
    ch = wa.load_character("humanoid").with_variants(body_scale=scale)
    contact = dataclasses.replace(CONTACT, boxes=[((-0.35, 0.0, height / 2), (0.25, 0.3, height / 2))])
    sim = wa.Simulation(ch, n, device=dev, outcomes=comp is not None, contact=contact)
    q = ch.rest_pose()
    q[:, 0] += rng.uniform(*SEAT_GAP, n) * scale - 0.1 if not keyed else 0.2
    sim.set_state(set_down(ch, q, STANDING_DEPTH), np.zeros((n, ch.nv)))
    if compound:
        m, params = lib["sit_stand_walk"], {"sit_down.height": height}
    else:
        sit, rise = ((wa.load_movement(KEYED / f"{k}.toml") for k in ("sit_down", "stand_up")) if keyed else
                     (lib["sit_down"], lib["stand_up"]))
        m = CompoundMovement("sit_stand", [[lib["stand"], sit, rise, lib["stand"]]])
        params = {"stand.time": 0.5, "stand#2.time": 2.0} | ({} if keyed else {"sit_down.height": height})
    sched = wa.Scheduler(sim, m, params=params, tick=TICK)
    sched.run()
    if comp is not None:
        comp.see(sim)
    node = {nd.movement.name: b for b, nd in enumerate(sched.movement.nodes)}
    done = lambda name: sched.node_state[:, node[name]] == ENDED  # noqa: E731
    return done("sit_down"), done("stand_up"), upright(sim) & (np.asarray(sched.status) == DONE)


def main(argv=None):
    global TICK
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--instances", type=int, default=1024)
    p.add_argument("--stance-s", type=int, default=60)
    p.add_argument("--sigma", default="0.02,0.05", help="joint perturbations of the stance runs, rad")
    p.add_argument("--distance", type=float, default=30.0)
    p.add_argument("--forces", default=",".join(f"{f:g}" for f in FORCES), help="push forces, N (for 0.2 s)")
    p.add_argument("--only", default="stance,walk,push,stand_walk,jump,postures,library,seat,compliance")
    p.add_argument("--explicit-contact", action="store_true",
                   help="the contact's normal damping explicit (ContactParams.implicit_damping off)")
    p.add_argument("--postures", default=",".join(POSTURES), help="the postures section's movements")
    p.add_argument("--no-peer", action="store_true", help="leave the walk's peer out (a device call's time)")
    p.add_argument("--tick", type=float, default=TICK, help="the scheduler's tick in every run, s (default "
                   f"{TICK:g}: what the scheduler picks above 256 instances when a movement has feedback)")
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    TICK = args.tick
    CONTACT.implicit_damping = not args.explicit_contact
    dev, only = resolve_device(args.device), set(args.only.split(","))
    ch, n = wa.load_character("humanoid"), args.instances
    comp = Compliance() if "compliance" in only else None
    lines, plots, t0 = [], {}, time.perf_counter()
    if "stance" in only:
        sigmas = [float(x) for x in args.sigma.split(",")]
        marks = sorted({s for s in (1, 2, 3, 5, 10, 20, 30, 60) if s <= args.stance_s} | {args.stance_s})
        lines += [f"Quiet stance, {n:,} humanoids, joints perturbed by N(0, sigma) and set down on the ground: "
                  "share upright", "", "| controller | sigma (rad) | " + " | ".join(f"{s} s" for s in marks) + " |",
                  "|---" * (len(marks) + 2) + "|"]
        for sigma in sigmas:
            fb = stance(ch, n, args.stance_s, sigma, dev, True, comp)
            keys = stance(ch, n, args.stance_s, sigma, dev, False, comp)
            for name, share in (("library `stand` (balance feedback)", fb), ("pose held by keys (peer)", keys)):
                lines.append(f"| {name} | {sigma:g} | " + " | ".join(f"{100 * share[s - 1]:.1f} %" for s in marks) + " |")
                print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)  # a row as soon as it is measured
            plots.setdefault("stance", []).append((sigma, fb, keys))
    if "walk" in only:
        lines += ["", f"Walking {args.distance:g} m on flat ground, {n:,} variants (stride U(0.4, 0.8) m per two steps, "
                  "step U(0.45, 0.65) s, body scale U(0.85, 1.15)): ", "",
                  "| controller | arrived | median distance (m) | 10th percentile (m) | least (m) |", "|---|---|---|---|---|"]
        for label, keys_only in (("library `walk_steps` (walk with feedback, then stand)", False),
                                 ("key-only gait: walk_start, walk_cycle, walk_stop (peer)", True)):
            if keys_only and args.no_peer:
                continue
            arrived, best, speed = walk(n, dev, args.distance, None if keys_only else comp, keys_only)
            lines.append(f"| {label} | {100 * arrived.mean():.1f} % | {np.median(best):.2f} | "
                         f"{np.percentile(best, 10):.2f} | {best.min():.2f} |")
            print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
            if not keys_only:
                plots["walk"] = best
                bins = (0.0, 0.45, 0.55, 0.65, np.inf)
                by = [(lo, hi, arrived[(speed >= lo) & (speed < hi)]) for lo, hi in zip(bins, bins[1:])]
                walk_by = "; ".join(f"{lo:g} to {hi:g} m/s: {100 * a.mean():.1f} % of {len(a)}" for lo, hi, a in by if len(a))
        lines += ["", "Arrived by speed, made similar to body scale 1 (stride / 2 / step / sqrt(scale)): " + walk_by + "."]
    if "push" in only:
        per = max(1, n // (DIRECTIONS * PHASES))
        forces = [float(x) for x in args.forces.split(",")]
        runs = {f: push(per, dev, f, comp) for f in forces}
        shares = {f: r[0] for f, r in runs.items()}
        heads = [f"{int(round(360 * i / DIRECTIONS))} deg" for i in range(DIRECTIONS)]
        lines += ["", f"Pushes of 0.2 s at the torso during the walk ({DIRECTIONS} directions x {PHASES} phases x {per} "
                  "variants each); share upright 3 s after the push began:", "",
                  "| force (N) | " + " | ".join(heads) + " | all |", "|---" * (DIRECTIONS + 2) + "|"]
        for f, s in shares.items():
            lines.append(f"| {f:g} | " + " | ".join(f"{100 * r.mean():.0f} %" for r in s) + f" | {100 * s.mean():.1f} % |")
        for label, ok in (("every instance survives", lambda s: s.min() == 1.0),
                          ("at least half survive", lambda s: s.mean() >= 0.5)):
            most = [max([f for f in forces if ok(shares[f][i])] or [float("nan")]) for i in range(DIRECTIONS)]
            lines += ["", f"Largest force x {PUSH_S:g} s (its impulse) that {label}, per direction: "
                      + ", ".join(f"{heads[i]} " + (f"none (not even {min(forces):g} N)" if np.isnan(m) else
                                  f"{m:g} N ({m * PUSH_S:g} N s)") for i, m in enumerate(most))]
        bins, mass = list(zip(SCALE_BINS, SCALE_BINS[1:])), float(ch.body_mass.sum())
        l1, l2, _ = segments(ch, np.zeros(1, int))
        sole = ch.support_pos[0][ch.support_body == ch.body_names.index("foot_l") + 1]  # m, in the foot's frame
        dv = ", ".join(f"{TARGET_N * PUSH_S / (mass * s**3):.2g} m/s at scale {s:g}" for s in (SCALE_BINS[0], 1.0, SCALE_BINS[-1]))
        lines += ["", f"By body scale (a push moves a light body more: the mass is {mass:g} kg x scale^3, so {TARGET_N:g} N x "
                  f"{PUSH_S:g} s, {TARGET_N * PUSH_S:g} N s, changes the centre of mass' velocity by {dv}):",
                  "", "| force (N) | " + " | ".join(f"scale {lo:g} to {hi:g}" for lo, hi in bins) + " |",
                  "|---" * (len(bins) + 1) + "|"]
        lines += [f"| {f:g} | " + " | ".join(f"{100 * b:.1f} %" for b in r[1]) + " |" for f, r in runs.items()]
        lines += ["", "Where each push left the body, at its end (at 0 N, when it would have ended): the capture point "
                  "(the CoM plus its velocity over sqrt(g / CoM height)) ahead of the stance ankle / beyond it toward the "
                  "stance foot's side, m, and the CoM's speed, m/s; medians per direction, made similar to body scale 1 "
                  f"(lengths / scale, speeds / sqrt(scale); the leg is {float(l1[0] + l2[0]):.2f} m long from hip to ankle, "
                  f"the sole reaches {sole[:, 0].max():.2f} m ahead of the ankle, {-sole[:, 0].min():.2f} m behind it and "
                  f"{np.abs(sole[:, 1]).max():.2f} m to its side):", "",
                  "| force (N) | " + " | ".join(heads) + " |",
                  "|---" * (DIRECTIONS + 1) + "|"]
        lines += [f"| {f:g} | " + " | ".join(f"{a:+.2f} / {b:+.2f}, {c:.2f}" for a, b, c in r[2]) + " |" for f, r in runs.items()]
        if TARGET_N in shares:
            plots["push"] = shares[TARGET_N]
    if "stand_walk" in only:
        lines += ["", f"Walking after `stand`, {n:,} variants (as above), `stand` for a while, then walk_steps of 12 "
                  "steps: share done and upright", "", "| controller | " + " | ".join(f"after {b:g} s of stand"
                                                                                  for b in STAND_WALK_S) + " |",
                  "|---" * (len(STAND_WALK_S) + 1) + "|"]
        for name, ease in (("`walk`, its keys eased from the start's pose into the plan (ease 1.5 s)", 1.5),
                           ("`walk` keyed from its plan at once (ease 0, peer)", 0.0)):
            ok = [stand_walk(n, dev, b, ease, comp if ease else None) for b in STAND_WALK_S]
            lines.append(f"| {name} | " + " | ".join(f"{100 * o.mean():.1f} %" for o in ok) + " |")
            print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
        lines += ["", f"Walking right after another movement, {n:,} variants (as above), `stand` 1 s, the movement at "
                  "its defaults, then walk_steps of 12 steps: share done and upright", "",
                  "| " + " | ".join(f"after `{m}`" for m in WALK_AFTER) + " |", "|---" * len(WALK_AFTER) + "|",
                  "| " + " | ".join(f"{100 * stand_walk(n, dev, 1.0, 1.5, comp, after=m).mean():.1f} %"
                                    for m in WALK_AFTER) + " |"]
        print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
    if "jump" in only:
        lines += ["", f"Jumps, {n:,} humanoids of body scale U(0.85, 1.15), the library's `jump` at its defaults, then "
                  f"`stand` {AFTER_JUMP_S:g} s: share upright at the end (no condition failed), and share that flew "
                  "(both feet off the ground 50 ms or more per jump, the pelvis 3 cm or more above its start), and both:", "",
                  "| start | controller | upright | flew | flew and upright |", "|---|---|---|---|---|"]
        for label, before, twice in JUMP_STARTS:
            for name, balance in (("`jump` (balance feedback)", True), ("`jump`, balance off: kp = kd = land_kd = 0 (peer)", False)):
                ok, flew = jump(n, dev, before, twice, balance, comp if balance else None)
                lines.append(f"| {label} | {name} | {100 * ok.mean():.1f} % | {100 * flew.mean():.1f} % | "
                             f"{100 * (ok & flew).mean():.1f} % |")
                print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
    if "postures" in only:
        lines += ["", f"Postures, {n:,} humanoids of body scale U(0.85, 1.15), `stand` 1 s, the movement, `stand` 2 s: "
                  "share upright at the end with no condition failed; its parameters at their defaults, or each but the "
                  "balance's gains drawn uniformly over its domain (and of those draws, the ones with its time in the "
                  "lowest third of its domain)", "",
                  "| movement | balanced, defaults | balanced, over the domains | of those, the fastest third | "
                  "keyed (peer), defaults |", "|---|---|---|---|---|"]
        for name in args.postures.split(","):
            ok, _ = posture(n, dev, name, False, comp=comp)
            row = f"| `{name}` | {100 * ok.mean():.1f} % | "
            if name == "greet":  # a compound: its parts' parameters are its own; no keyed version
                row += "| | |"
            else:
                run = {}
                drawn, fast = posture(n, dev, name, True, comp=comp, keep=run)
                peer, _ = posture(n, dev, name, False, keyed=True)
                fast = drawn[fast]
                row += (f"{100 * drawn.mean():.1f} % | {100 * fast.mean():.1f} % of {len(fast)} | "
                        f"{100 * peer.mean():.1f} % |")
                if name == "turn":  # how far round the upright ones face, against the angle asked
                    miss = heading(run["sim"].q[:, 3:7]) - run["params"]["turn.angle"]
                    miss = np.abs((miss + np.pi) % (2 * np.pi) - np.pi)[drawn]
                    turned = (f"`turn` over its domains: the upright ones face the angle asked within "
                              f"{np.mean(miss):.3f} rad on average, {np.percentile(miss, 95):.3f} rad for 95 %, "
                              f"{miss.max():.3f} rad at most.")
            lines.append(row)
            print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
        if "turn" in args.postures.split(","):
            lines += ["", turned]
            print(turned, flush=True)
    if "library" in only:
        lines += ["", f"Every library movement but {', '.join(NOT_STANDING)} (`stand` is the stance above), {n:,} "
                  "humanoids of body scale U(0.85, 1.15), `stand` 1 s, the movement at its defaults, `stand` 2 s: "
                  "share upright at the end with no condition failed", "", "| movement | upright |", "|---|---|"]
        for name in sorted(m for m in library() if m not in NOT_STANDING):
            lines.append(f"| `{name}` | {100 * posture(n, dev, name, False, comp=comp)[0].mean():.1f} % |")
            print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
    if "seat" in only:
        lines += ["", f"Sitting down and standing up, {n:,} humanoids of body scale U(0.85, 1.15), the ankles U("
                  f"{SEAT_GAP[0]:g}, {SEAT_GAP[1]:g}) m x scale in front of the seat, `stand` 0.5 s, `sit_down`, "
                  "`stand_up`, `stand` 2 s: share that sat, got up, and ended upright with no condition failed; "
                  "`sit_stand_walk` (then `stand` 2 s and 6 steps of `walk_steps`): share done and upright", "",
                  "| seat height | movements | sat | got up | upright at the end |", "|---|---|---|---|---|"]
        for height in SEAT_HEIGHTS:
            for label, keyed in (("balanced (motions/seat.py)", False), ("keyed (peer)", True)):
                sat, rose, ok = seat(n, dev, height, keyed=keyed, comp=None if keyed else comp)
                lines.append(f"| {height:g} m | {label} | {100 * sat.mean():.1f} % | {100 * rose.mean():.1f} % | "
                             f"{100 * ok.mean():.1f} % |")
                print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
        sat, rose, ok = seat(n, dev, 0.44, compound=True, comp=comp)
        lines.append(f"| 0.44 m | `sit_stand_walk` | {100 * sat.mean():.1f} % | {100 * rose.mean():.1f} % | "
                     f"{100 * ok.mean():.1f} % |")
        print(lines[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
    if comp is not None:
        lines += ["", f"Muscle compliance over every step of every instance of the runs above "
                  f"(up to {comp.steps:,} instance-steps; a failed instance stops): highest "
                  f"strain {comp.worst:.4f} (limit 1: StrainF x VFC), fastest strain change {comp.worst_rate:.4f} of "
                  "its rise / fall rate (limit 1: StrainSpd)."]
    lines += ["", f"Wall time: {time.perf_counter() - t0:.0f} s."]
    device = wp.get_device(dev)
    tag = f"{'cuda' if device.is_cuda else 'cpu'}_{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}"
    for png in [] if args.no_results else _plot(plots, pathlib.Path(__file__).parent, tag):
        lines += ["", f"![{png.stem}]({png.name})"]
    name = device.name if device.is_cuda else f"CPU (the step in up to {cpu_count()} threads)"
    report("capability", name, "capability.py", argv, "the built-in humanoid with the motion library (issue 5).",
           lines, not args.no_results)


def _plot(plots, folder, tag):
    """One PNG per plotted section in folder (capability_<section>_<tag>.png, each written to a
    temporary file and renamed); the paths written ([] without matplotlib)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    paths = []
    for kind, data in plots.items():
        fig, ax = plt.subplots(figsize=(4.5, 3.5))
        if kind == "stance":
            for sigma, fb, keys in data:
                for share, label, style in ((fb, "stand", "-"), (keys, "keys only", ":")):
                    ax.plot(np.arange(1, len(share) + 1), 100 * share, style, label=f"{label}, {sigma:g} rad")
            ax.set(xlabel="time (s)", ylabel="upright (%)", title="quiet stance")
            ax.legend()
        elif kind == "walk":
            ax.hist(data, bins=30)
            ax.set(xlabel="distance walked (m)", ylabel="variants", title="walking")
        else:
            im = ax.imshow(100 * data, vmin=0, vmax=100, aspect="auto")
            ax.set(xlabel="gait phase (quarter of a cycle)", ylabel="direction (x 45 deg)",
                   title=f"{TARGET_N:g} N x {PUSH_S:g} s push")
            fig.colorbar(im, ax=ax, label="upright (%)")
        fig.tight_layout()
        path = folder / f"capability_{kind}_{tag}.png"
        tmp = path.with_suffix(".tmp.png")
        fig.savefig(tmp, dpi=90)
        tmp.replace(path)
        plt.close(fig)
        paths.append(path)
    return paths


if __name__ == "__main__":
    main()
