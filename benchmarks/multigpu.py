"""Scaling over the GPUs of one host: character-steps per second on 1, 2, 4, 8 devices.

    python benchmarks/multigpu.py [--per-device 32768] [--steps 500] [--devices cuda:0,cuda:1,...]

The built-in humanoid, ``--per-device`` instances on each device (one Simulation per device,
holding its rest pose through its muscles, with contact), stepped by one host thread per device
in chunks of 100 steps (one CUDA graph each). Scaling efficiency = rate on k devices / (k x the rate on
one). The peer, measured in the same run: MuJoCo Warp's ``step`` on the same model with nworld =
``--per-device`` on the first device. Appends to benchmarks/RESULTS.md. With ``--devices cpu,cpu``
it runs the same code on the CPU (a check of the code path, not a measurement of scaling).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import threading
import time

import mujoco
import warp as wp

import warpanim as wa

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402
from step import bench_mujoco_warp  # noqa: E402


def rate(sims, steps) -> float:
    """Character-steps per second of these simulations stepped side by side, one thread each."""
    def run(sim):
        for _ in range(steps // 100):
            sim.step(100)
        wp.synchronize_device(sim.device)
    for s in sims:  # warm-up: compile, capture the graph
        s.step(100)
        wp.synchronize_device(s.device)
    threads = [threading.Thread(target=run, args=(s,)) for s in sims]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return sum(s.n for s in sims) * (steps // 100 * 100) / (time.perf_counter() - t0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--per-device", type=int, default=32768)
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--devices", default=None, help="default: every CUDA device")
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    devices = args.devices.split(",") if args.devices else [d.alias for d in wp.get_cuda_devices()]
    if not devices:
        p.error("no CUDA device: give --devices (e.g. cpu,cpu to check the code path)")
    ch = wa.load_character("humanoid")
    counts = [k for k in (1, 2, 4, 8) if k <= len(devices)]
    lines = ["| devices | instances | char-steps / s | char-s / s | scaling efficiency |", "|---|---|---|---|---|"]
    base = None
    for k in counts:
        sims = [wa.Simulation(ch, args.per_device, device=d) for d in devices[:k]]
        r = rate(sims, args.steps)
        base = base or r
        lines.append(f"| {k} | {k * args.per_device:,} | {r:,.0f} | {r * 1e-3:,.0f} | {r / (k * base):.2f} |")
        print(lines[-1], flush=True)
        del sims
    if wp.get_device(devices[0]).is_cuda:
        mjm = mujoco.MjModel.from_xml_path(ch.source)
        mw = bench_mujoco_warp(mjm, args.per_device, devices[0], 100)
        if mw:
            lines += ["", f"MuJoCo Warp step, same model, nworld = {args.per_device:,} on {devices[0]} "
                      f"(dt = {mw[1] * 1e3:g} ms): {args.per_device / mw[0]:,.0f} char-steps / s, "
                      f"{args.per_device * mw[1] / mw[0]:,.0f} char-s / s."]
    names = sorted({wp.get_device(d).name for d in devices})
    report("multigpu", f"{len(devices)} x {', '.join(names)}", "multigpu.py", argv,
           f"Built-in humanoid, {args.per_device:,} instances per device at dt = 1 ms, one host thread per "
           "device, chunks of 100 steps.", lines, not args.no_results)


if __name__ == "__main__":
    main()
