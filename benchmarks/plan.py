"""How long a crowd of distinct gaits waits for its walking plans: the library walk's planning.

    python benchmarks/plan.py [--gaits 64] [--workers 1,0] [--steps 12]

Before the first step, ``walk`` plans every distinct gait of its instances (motions/gait.py,
motions/walk.py's ``GaitPlans``): footsteps, the pendulum's CoM and the full-body poses,
corrected three times for the full-body ZMP; numpy on the host, the CoM, kinematics and
inverse dynamics in Warp's kernels on the default device (CUDA where Warp finds a GPU). The
plans are made in threads (``GaitPlans.WORKERS``), each on a share of them.

--gaits n distinct gaits, as capability.py's walks draw them (stride U(0.4, 0.8) m, step
U(0.45, 0.65) s, body scale U(0.85, 1.15); seeded), each planned from scratch for each number
of workers in --workers (0: GaitPlans' default, as many as this process has CPUs, at most 8),
each making at most GaitPlans.CHUNK plans at once. The peer, in the same run, is
the planning of one worker, which is how it ran before 2026-12-23 (MuJoCo has no gait planner
to compare with). Reported: seconds in all and per gait, and whether the plans are those of one
worker bit for bit. Appends to benchmarks/RESULTS.md.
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
from warpanim.motions.walk import GaitPlans, planned_steps, planning_threads
from warpanim.simulation import cpu_count

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402


def plan(ch, stride, step, steps, workers):
    """(seconds, the plans' stacked arrays in the order of the gaits) for ``workers`` threads."""
    plans = GaitPlans()
    plans.WORKERS = workers
    t0 = time.perf_counter()
    r = plans.get(ch, stride, step, steps)
    dt = time.perf_counter() - t0
    return dt, [a[r] for a in (plans.Q, plans.vy, plans.cx, plans.ankle, plans.len)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gaits", type=int, default=64)
    ap.add_argument("--workers", default="1,0", help="comma-separated; 0: GaitPlans' default")
    ap.add_argument("--steps", type=int, default=12, help="steps of each walk (at most 11 are planned)")
    ap.add_argument("--no-save", action="store_true")
    args = ap.parse_args(argv)
    wp.config.quiet = True
    rng = np.random.default_rng(0)
    n = args.gaits
    stride, step, scale = rng.uniform(0.4, 0.8, n), rng.uniform(0.45, 0.65, n), rng.uniform(0.85, 1.15, n)
    ch = wa.load_character("humanoid").with_variants(body_scale=scale)
    steps = planned_steps(np.full(n, args.steps))
    plan(ch, stride[:1], step[:1], steps[:1], 1)  # the kernels loaded
    workers = [1] + [w for w in dict.fromkeys(int(w) or planning_threads() for w in args.workers.split(",")) if w != 1]
    rows = []
    for w in workers:  # one worker first: the reference
        dt, arrays = plan(ch, stride, step, steps, w)
        ref = arrays if w == 1 else ref
        rows.append((w, dt, all(np.array_equal(a, b) for a, b in zip(arrays, ref))))
    base = rows[0][1]
    lines = ["| workers | s | s per gait | speed-up | plans bit for bit those of one worker |", "|---|---|---|---|---|"]
    lines += [f"| {w}{' (peer)' if w == 1 else ''} | {dt:.2f} | {dt / n:.3f} | {base / dt:.2f} | "
              f"{'yes' if same else 'no'} |" for w, dt, same in rows]
    dev = resolve_device()
    name = wp.get_device(dev).name if dev.startswith("cuda") else "CPU"
    about = (f"{n} distinct gaits of {args.steps} steps (planned: {int(steps[0])}) for the built-in humanoid, "
             f"planned from scratch; kernels on {dev}, this process with {cpu_count()} CPUs (docstring).")
    report("plan", f"{name}, {cpu_count()} CPUs", "plan.py", argv, about, lines, not args.no_save)


if __name__ == "__main__":
    main()
