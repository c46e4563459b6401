"""Throughput of a parameter sweep: variants per second of a jump, by batch size.

    python benchmarks/sweep.py [--device cuda:0] [--variants 65536] [--batches 4096,16384,65536]

scenes/jump_sweep.toml: the library's ``jump`` (crouch, push-off, flight, landing, 2.5 s
simulated at dt = 1 ms) over a Latin hypercube of its depth, push-off time and landing depth and
the muscle strength, on the built-in humanoid, ``--variants`` samples; each sweep is the whole ``wa.sweep`` (design, batches, scheduler,
outcomes, merged table) into a fresh folder, after one small warm-up sweep that compiles the
kernels. Also printed: the batch size the memory fit picks. Peers, same run, same model and
simulated time: MuJoCo Warp's ``step`` with nworld = the largest batch (GPU only), and MuJoCo's
``mj_step`` on one CPU thread; both step the passive model (no controller, no conditions).
Appends to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import sys
import tempfile
import time

import mujoco
import warp as wp

import warpanim as wa
from warpanim._warp import resolve_device
from warpanim.simulation import default_block_dim

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402
from step import bench_mujoco_cpu, bench_mujoco_warp  # noqa: E402

sweep_mod = importlib.import_module("warpanim.sweep")
SCENE = pathlib.Path(wa.__file__).parent / "scenes" / "jump_sweep.toml"  # scenes/jump_sweep.toml


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--variants", type=int, default=None, help="default 65536 on CUDA, 256 on the CPU")
    p.add_argument("--batches", default=None, help="batch sizes (default 4096,16384,65536 on CUDA, 64,256 on the CPU)")
    p.add_argument("--no-peer", action="store_true", help="skip MuJoCo Warp (its kernels take minutes to compile)")
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    cuda = wp.get_device(dev).is_cuda
    variants = args.variants or (65536 if cuda else 256)
    batches = [int(b) for b in (args.batches or ("4096,16384,65536" if cuda else "64,256")).split(",")]
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="warpanim-sweep-bench-"))
    scene = SCENE
    sc = wa.load_scene(scene)
    table, duration = sc.sweep, sc.duration
    spec = lambda n, b: wa.parse_sweep(table, "sweep", samples=n, batch=b)  # noqa: E731
    wa.sweep(scene, spec(256, 256), tmp / "warmup", devices=[dev], progress=False)
    fit = sweep_mod.fit_batch(sweep_mod.Plan(scene, spec(variants, 0)), dev)
    compile_s = {}  # the step's module at each batch's CUDA block size, compiled before it is timed
    for b in batches:
        t0 = time.perf_counter()
        wp.load_module("warpanim.kernels.step", device=dev, block_dim=default_block_dim(b, dev))
        compile_s[b] = time.perf_counter() - t0
    lines = ["| batch | batches | wall (s) | variants / s | char-s / s | done | failed | running |",
             "|---|---|---|---|---|---|---|---|"]
    for b in batches:
        t0 = time.perf_counter()
        res = wa.sweep(scene, spec(variants, b), tmp / f"b{b}", devices=[dev], progress=False)
        wall = time.perf_counter() - t0
        s = res.table["status"]
        lines.append(f"| {b:,} | {res.batches} | {wall:.2f} | {variants / wall:,.0f} | {variants * duration / wall:,.0f} "
                     f"| {(s == 'done').sum():,} | {(s == 'failed').sum():,} | {(s == 'running').sum():,} |")
        print(lines[-1], flush=True)
    ch = wa.load_character("humanoid")
    mjm = mujoco.MjModel.from_xml_path(ch.source)
    cpu_t, cpu_dt = bench_mujoco_cpu(mjm)
    peers = [f"MuJoCo CPU (1 thread, passive, dt = {cpu_dt * 1e3:g} ms): {1 / (duration / cpu_dt * cpu_t):,.1f} "
             "variants / s"]
    if cuda and not args.no_peer:
        mw = bench_mujoco_warp(mjm, max(batches), dev, 100)
        if mw:
            peers.append(f"MuJoCo Warp step (passive, nworld = {max(batches):,}, dt = {mw[1] * 1e3:g} ms): "
                         f"{max(batches) / (duration / mw[1] * mw[0]):,.0f} variants / s")
    lines += ["", "Step compiled before timing, per block size (s; about 0 when Warp's kernel cache has it): "
              + ", ".join(f"{default_block_dim(b, dev)} threads {compile_s[b]:.1f}" for b in batches)]
    lines += ["", f"Memory fit (half the free device memory, measured on a probe): {fit:,} instances per batch.", ""]
    lines += [f"- {x}" for x in peers]
    name = wp.get_device(dev).name if cuda else "CPU (1 thread)"
    report("sweep", name, "sweep.py", argv,
           f"{variants:,}-variant Latin-hypercube sweep of the library's jump (depth, push-off time, landing "
           f"depth, strength), {duration} s simulated at dt = 1 ms per variant, the whole `wa.sweep` into a "
           "fresh folder; char-s / s: simulated character-seconds per wall second.", lines, not args.no_results)


if __name__ == "__main__":
    main()
