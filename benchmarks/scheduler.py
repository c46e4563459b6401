"""What the scheduler costs: host time of a crowd changing movement, or walking with feedback.

    python benchmarks/scheduler.py [--device cuda:0] [--sizes 1024,8192] [--ticks 0.005,0.01,0.02]
        [--movement arms|walk|stand|jump|squat|step_left|turn]

* arms (the default): the built-in humanoid raises and lowers its arms in turn, 8 movements in
  sequence, each lasting 0.4-0.6 s (a different duration per instance, so that transitions
  spread over the ticks; 0.5 s on average); each ends on its final condition.
* walk: capability.py's walking crowd (stride, step time and body scale varied per instance,
  its seed), the library's ``walk`` with its feedback, whose keys are recomputed from the state
  at every tick: the scheduler's cost is then mostly the walk's.
* stand: capability.py's stance crowd (joints perturbed by N(0, 0.02) rad, set down on the
  ground), the library's ``stand`` with its balance feedback at every tick.
* jump: capability.py's jumping crowd (body scale U(0.85, 1.15), its seed, set down on the
  ground at rest), the library's ``jump`` at its defaults (about 2 s), then ``stand``: both
  recompute their keys from the state at every tick.
* squat, step_left, turn: the jumping crowd's start, the library's ``squat`` (2.5 s),
  ``step_left`` or ``turn`` (2.8 s each) at its defaults, then ``stand`` (motions/posture.py,
  motions/side_step.py, motions/turn.py: keys from the state at every tick, in one kernel each).
Measured: the wall time of ``Scheduler.run`` for 4 s of simulated time, and the wall time of
the simulation's steps within it (synchronised after each chunk); the host's share is the
rest over the scheduler's wall time. There is no peer: neither MuJoCo nor MuJoCo Warp schedules
movements; the reference is the simulation's own steps in the same run. (Before 2026-12-18 the
reference was a bare simulation stepped apart, at rest: a walking crowd's steps cost more than a
standing one's, so that would count part of the walk's contacts as the host's.) Appends to
benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
import warp as wp

import warpanim as wa
from warpanim._warp import resolve_device
from warpanim.simulation import cpu_count

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402

DURATION = 4.0
FEEDBACK_THEN_STAND = ("jump", "squat", "step_left", "turn")  # the library's, then stand


class Arms(wa.ElementaryMovement):
    """Both shoulders to ``angle`` in ``time`` s."""

    dofs = ("shoulder_flex_l", "shoulder_flex_r")
    params = (wa.Param("angle", "float", (-1.0, 3.0), 1.2, "rad"), wa.Param("time", "float", (0.1, 2.0), 0.5, "s"))

    def __init__(self, name, angle):
        self.name, self.angle = name, angle
        self.params = (wa.Param("angle", "float", (-1.0, 3.0), angle, "rad"), Arms.params[1])

    def duration(self, params):
        return params["time"]

    def keys(self, t, state, params):
        key = (params["time"][:, None], params["angle"][:, None])
        return {d: key for d in self.dofs}


def plan():
    parts = [wa.Part(Arms("raise" if k % 2 == 0 else "lower", 1.2 if k % 2 == 0 else 0.0), f"m{k}")
             for k in range(8)]
    return wa.CompoundMovement("arms", [parts], merge={"time": [f"m{k}.time" for k in range(8)]})


def setup(ch, n, dev, tick, movement):
    """A simulation of n instances and its scheduler running ``movement`` (arms, walk, stand, or one of
    FEEDBACK_THEN_STAND)."""
    import capability
    if movement == "walk":
        return capability.walk_setup(n, dev, lambda stride: np.full(len(stride), 12), tick=tick)[:2]
    if movement == "stand":
        sim = wa.Simulation(ch, n, device=dev, contact=capability.CONTACT)
        sim.set_state(capability.perturbed(ch, n, 0.02), np.zeros((n, ch.nv)))
        return sim, wa.Scheduler(sim, capability.library()["stand"], params={"time": 60.0}, tick=tick)
    if movement in FEEDBACK_THEN_STAND:
        lib = capability.library()
        ch = ch.with_variants(body_scale=np.random.default_rng(2).uniform(0.85, 1.15, n))
        sim = wa.Simulation(ch, n, device=dev, contact=capability.CONTACT)
        sim.set_state(capability.set_down(ch, ch.rest_pose(), capability.STANDING_DEPTH), np.zeros((n, ch.nv)))
        then = wa.CompoundMovement(f"{movement}_stand", [[lib[movement], lib["stand"]]])
        return sim, wa.Scheduler(sim, then, params={"stand.time": 60.0}, tick=tick)
    times = np.random.default_rng(0).uniform(0.4, 0.6, n)
    sim = wa.Simulation(ch, n, dt=1e-3, device=dev)
    return sim, wa.Scheduler(sim, plan(), params={"time": times}, tick=tick)


def measure(ch, n, dev, tick, movement="arms"):
    """Wall time (s) of the scheduler's run, of the simulation steps within it (synchronised
    after each), the ticks, the movement starts and the failed instances."""
    sync = lambda: wp.synchronize_device(dev)  # noqa: E731
    for _ in range(2):  # the first run compiles, captures (and plans the walks)
        sim, sched = setup(ch, n, dev, tick, movement)
        step, spent = sim.step, [0.0]

        def timed(*args, **kwargs):
            t = time.perf_counter()
            step(*args, **kwargs)
            sync()
            spent[0] += time.perf_counter() - t

        sim.step = timed
        sync()
        t0 = time.perf_counter()
        sched.run(duration=DURATION)
        sync()
        t_sched = time.perf_counter() - t0
    ticks = int(round(DURATION / (sim.dt * sched.tick_steps)))
    e = sched.events
    transitions = int((e["kind"] == wa.scheduler.EVENT_KINDS.index("start")).sum())
    return t_sched, spent[0], ticks, transitions, int((sched.status == wa.scheduler.FAILED).sum())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--sizes", default=None)
    p.add_argument("--ticks", default="0.005,0.01,0.02", help="scheduler tick intervals, s")
    p.add_argument("--movement", choices=("arms", "walk", "stand") + FEEDBACK_THEN_STAND, default="arms")
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    cuda = wp.get_device(dev).is_cuda
    sizes = [int(s) for s in (args.sizes or ("1024,8192" if cuda else "256")).split(",")]
    ch = wa.load_character("humanoid")
    lines = ["| N | tick (ms) | scheduler wall (s) | steps wall (s) | host share | host per tick (ms) "
             "| movement starts | failed |", "|" + "---|" * 8]
    for n in sizes:
        for tick in [float(t) for t in args.ticks.split(",")]:
            ts, tb, ticks, starts, failed = measure(ch, n, dev, tick, args.movement)
            row = (f"| {n} | {tick * 1e3:g} | {ts:.3f} | {tb:.3f} | {max(ts - tb, 0) / ts:.1%} "
                   f"| {max(ts - tb, 0) / ticks * 1e3:.3f} | {starts} | {failed} |")
            lines.append(row)
            print(row, flush=True)
    name = wp.get_device(dev).name if cuda else f"CPU (the step in up to {cpu_count()} threads)"
    what = {"walk": "capability.py's walking crowd (library walk, keys recomputed from the state at every tick; "
                    "stride, step time and body scale per instance)",
            "stand": "capability.py's stance crowd (library stand, keys recomputed from the state at every tick; "
                     "joints perturbed by N(0, 0.02) rad)",
            "arms": "8 arm movements in sequence of 0.4-0.6 s each"}.get(args.movement) or (
        f"capability.py's jumping crowd (library {args.movement}, then stand, keys recomputed from the state at every "
        "tick; body scale per instance)")
    report("scheduler", name, "scheduler.py", argv,
           f"Built-in humanoid, {what}, {DURATION:g} s simulated at "
           "dt = 1 ms; host share = (scheduler wall - wall of the steps within it) / scheduler wall. No peer (MuJoCo and "
           "MuJoCo Warp have no movement scheduler); the simulation's own steps are the reference.", lines,
           not args.no_results)


if __name__ == "__main__":
    main()
