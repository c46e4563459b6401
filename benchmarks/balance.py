"""Capability of quiet stance: the share of humanoids still upright over time.

    python benchmarks/balance.py [--device cuda:0] [--instances 1024] [--seconds 60] [--sigma 0.05]

N built-in humanoids start in the standing pose with every joint DOF perturbed by N(0, sigma) rad
(clipped to its range), at rest, and run the library's ``stand`` (ankle-strategy balance,
keys recomputed every 10 ms) for the given time. Upright: the pelvis above 0.75 m (standing:
0.93 m) and no failure. The peer, same run, same perturbations: the standing pose held by keys
alone (no feedback). Appends to benchmarks/RESULTS.md; the issue's target is 100 % for 60 s.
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
from warpanim.motions import library

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402

UPRIGHT_Z = 0.75  # m, pelvis height


def perturbed(ch, n, sigma, seed=0):
    q = np.repeat(ch.rest_pose(), n, 0)
    q[:, 7:] += np.random.default_rng(seed).normal(0.0, sigma, (n, ch.nq - 7))
    q[:, 7:] = np.clip(q[:, 7:], ch.dof_range[6:, 0], ch.dof_range[6:, 1])
    return q


def run(ch, n, seconds, sigma, dev, feedback: bool):
    """Share upright [seconds] after each whole second, and the wall time."""
    sim = wa.Simulation(ch, n, device=dev)
    sim.set_state(perturbed(ch, n, sigma), np.zeros((n, ch.nv)))
    rest = ch.rest_pose()[0]
    stand = library()["stand"]
    for k, name in enumerate(ch.dof_names[6:], 6):
        if not feedback or name not in stand.dofs:
            sim.set_keys(name, [0.5], np.full((n, 1), rest[ch.jnt_qposadr[ch.dof_jnt[k]]]))
    sched = wa.Scheduler(sim, stand, params={"time": float(seconds)}, tick=0.01) if feedback else None
    share, t0 = [], time.perf_counter()
    for _ in range(int(seconds)):
        sched.run(duration=1.0) if feedback else sim.step(int(round(1.0 / sim.dt)))
        share.append(float(((sim.q[:, 2] > UPRIGHT_Z) & (sim.status == 0)).mean()))
    return share, time.perf_counter() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--instances", type=int, default=1024)
    p.add_argument("--seconds", type=int, default=60)
    p.add_argument("--sigma", type=float, default=0.05)
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    ch = wa.load_character("humanoid")
    fb, wall = run(ch, args.instances, args.seconds, args.sigma, dev, True)
    keys, _ = run(ch, args.instances, args.seconds, args.sigma, dev, False)
    marks = sorted({s for s in (1, 2, 3, 5, 10, 20, 30, 60) if s <= args.seconds} | {args.seconds})
    lines = ["| controller | " + " | ".join(f"{s} s" for s in marks) + " |", "|---" * (len(marks) + 1) + "|"]
    for name, share in (("stand (ankle feedback)", fb), ("pose held by keys (peer)", keys)):
        lines.append(f"| {name} | " + " | ".join(f"{100 * share[s - 1]:.1f} %" for s in marks) + " |")
        print(lines[-1], flush=True)
    lines += ["", f"Wall time of the feedback run: {wall:.1f} s."]
    name = wp.get_device(dev).name if wp.get_device(dev).is_cuda else "CPU (1 thread)"
    report("balance", name, "balance.py", argv,
           f"quiet stance of {args.instances:,} humanoids, joints perturbed by N(0, {args.sigma:g}) rad, share upright "
           "(pelvis above 0.75 m) after each time; target 100 % at 60 s.", lines, not args.no_results)


if __name__ == "__main__":
    main()
