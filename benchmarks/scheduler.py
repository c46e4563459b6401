"""What the scheduler costs: host time of a crowd changing movement every 0.5 s per instance.

    python benchmarks/scheduler.py [--device cuda:0] [--sizes 1024,8192] [--ticks 0.005,0.01,0.02]

The built-in humanoid raises and lowers its arms in turn, 8 movements in sequence, each
lasting 0.4-0.6 s (a different duration per instance, so that transitions spread over the
ticks; 0.5 s on average); each ends on its final condition. Measured: the wall time of
``Scheduler.run`` for 4 s of simulated time, and the wall time of the same steps in the same
chunks without the scheduler; the host's share is the difference over the scheduler's wall
time. There is no peer: neither MuJoCo nor MuJoCo Warp schedules movements; the reference is
the bare simulation in the same run. Appends to benchmarks/RESULTS.md.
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

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402

DURATION = 4.0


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


def measure(ch, n, dev, tick):
    rng = np.random.default_rng(0)
    times = rng.uniform(0.4, 0.6, n)
    sync = lambda: wp.synchronize_device(dev)  # noqa: E731
    for _ in range(2):  # the first run compiles and captures
        sim = wa.Simulation(ch, n, dt=1e-3, device=dev)
        sched = wa.Scheduler(sim, plan(), params={"time": times}, tick=tick)
        sync()
        t0 = time.perf_counter()
        sched.run(duration=DURATION)
        sync()
        t_sched = time.perf_counter() - t0
    ticks = int(round(DURATION / (sim.dt * sched.tick_steps)))
    bare = wa.Simulation(ch, n, dt=1e-3, device=dev)
    bare.step(sched.tick_steps)
    sync()
    t0 = time.perf_counter()
    for _ in range(ticks):
        bare.step(sched.tick_steps)
    sync()
    t_bare = time.perf_counter() - t0
    e = sched.events
    transitions = int((e["kind"] == wa.scheduler.EVENT_KINDS.index("start")).sum())
    return t_sched, t_bare, ticks, transitions, int((sched.status == wa.scheduler.FAILED).sum())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--sizes", default=None)
    p.add_argument("--ticks", default="0.005,0.01,0.02", help="scheduler tick intervals, s")
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    cuda = wp.get_device(dev).is_cuda
    sizes = [int(s) for s in (args.sizes or ("1024,8192" if cuda else "256")).split(",")]
    ch = wa.load_character("humanoid")
    lines = ["| N | tick (ms) | scheduler wall (s) | bare steps wall (s) | host share | host per tick (ms) "
             "| movement starts | failed |", "|" + "---|" * 8]
    for n in sizes:
        for tick in [float(t) for t in args.ticks.split(",")]:
            ts, tb, ticks, starts, failed = measure(ch, n, dev, tick)
            row = (f"| {n} | {tick * 1e3:g} | {ts:.3f} | {tb:.3f} | {max(ts - tb, 0) / ts:.1%} "
                   f"| {max(ts - tb, 0) / ticks * 1e3:.3f} | {starts} | {failed} |")
            lines.append(row)
            print(row, flush=True)
    name = wp.get_device(dev).name if cuda else "CPU (1 thread)"
    report("scheduler", name, "scheduler.py", argv,
           f"Built-in humanoid, 8 arm movements in sequence of 0.4-0.6 s each, {DURATION:g} s simulated at "
           "dt = 1 ms; host share = (scheduler wall - bare steps wall) / scheduler wall. No peer (MuJoCo and "
           "MuJoCo Warp have no movement scheduler); the bare simulation is the reference.", lines,
           not args.no_results)


if __name__ == "__main__":
    main()
