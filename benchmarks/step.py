"""Throughput of the full simulation step against MuJoCo Warp and MuJoCo, same models, same run.

    python benchmarks/step.py [--device cuda:0] [--sizes 1,64,1024,8192,65536] [--steps 100] [--explicit-contact]

Models: warpanim's humanoid and MuJoCo Warp's test humanoid (mujoco_warp/test_data/humanoid).
warpanim runs its fused step (contact, hybrid inverse dynamics, muscles, forward dynamics,
re-interpolation) at its stable dt = 1 ms, a chunk of ``--steps`` steps as one CUDA graph;
MuJoCo Warp runs ``mjw.step`` at each model's own timestep, also captured; MuJoCo runs mj_step
on one CPU thread. Reported: ns per character-step and simulated character-seconds per wall
second (N dt / time per step). --explicit-contact: warpanim's contact damping explicit
(ContactParams.implicit_damping off; on by default). On the CPU, warpanim steps its instances in
one thread and then in --threads (Simulation's threads; by default as many as the process has
CPUs, at least 16 instances each), MuJoCo in one. Prints a table and appends it to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys

import mujoco
import warp as wp

import warpanim as wa
from warpanim._warp import resolve_device

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report, timeit  # noqa: E402


def bench_warpanim(ch, n, dev, steps, dt=1e-3, block_dim=None, implicit=True, threads=None):
    sim = wa.Simulation(ch, n, dt=dt, device=dev, block_dim=block_dim, threads=threads,
                        contact=wa.ContactParams(implicit_damping=implicit))
    sync = lambda: wp.synchronize_device(dev)  # noqa: E731
    t = timeit(lambda: sim.step(steps), sync) / steps
    failed = int((sim.status != 0).sum())
    return t, dt, failed, sim.block_dim if wp.get_device(dev).is_cuda else sim.threads


def bench_mujoco_warp(mjm, n, dev, steps):
    try:
        import mujoco_warp as mjw
    except ImportError:
        return None
    with wp.ScopedDevice(dev):
        m = mjw.put_model(mjm)
        d = mjw.make_data(mjm, nworld=n, nconmax=48, njmax=256)

        def chunk():
            for _ in range(steps):
                mjw.step(m, d)
        chunk()
        with wp.ScopedCapture() as cap:
            chunk()
        t = timeit(lambda: wp.capture_launch(cap.graph), wp.synchronize) / steps
    return t, mjm.opt.timestep


def bench_mujoco_cpu(mjm):
    d = mujoco.MjData(mjm)
    return timeit(lambda: mujoco.mj_step(mjm, d), lambda: None), mjm.opt.timestep


def mjwarp_humanoid() -> pathlib.Path | None:
    try:
        import mujoco_warp
    except ImportError:
        return None
    p = pathlib.Path(mujoco_warp.__file__).parent / "test_data" / "humanoid" / "humanoid.xml"
    return p if p.is_file() else None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--sizes", default=None)
    p.add_argument("--steps", type=int, default=100, help="steps per captured chunk")
    p.add_argument("--no-results", action="store_true")
    p.add_argument("--only-ours", action="store_true", help="only warpanim's humanoid (beside its peers)")
    p.add_argument("--block-dims", default=None, help="also time warpanim's step at these CUDA block sizes")
    p.add_argument("--explicit-contact", action="store_true", help="warpanim's contact damping explicit")
    p.add_argument("--threads", type=int, default=None, help="on the CPU: warpanim's threads besides one "
                   "(default: its CPUs)")
    args = p.parse_args(argv)
    dev = resolve_device(args.device)
    cuda = wp.get_device(dev).is_cuda
    sizes = [int(s) for s in (args.sizes or ("1,64,1024,8192,65536" if cuda else "1,16,256")).split(",")]
    models = [("warpanim humanoid", "humanoid")]
    if mjwarp_humanoid() and not args.only_ours:
        models.append(("MuJoCo Warp humanoid", str(mjwarp_humanoid())))
    lines = [f"| model | N | {'threads / block' if cuda else 'CPU threads'} | warpanim ns / char-step | warpanim char-s / s | failed | MuJoCo Warp ns / char-step "
             "| MuJoCo Warp char-s / s | warpanim / MuJoCo Warp (char-s / s) | MuJoCo CPU char-s / s (1 thread) |",
             "|" + "---|" * 10]
    for label, src in models:
        ch = wa.load_character(src)
        mjm = mujoco.MjModel.from_xml_path(ch.source)
        cpu_t, cpu_dt = bench_mujoco_cpu(mjm)
        # on the CPU, one thread and then --threads (by default its CPUs), each size in turn
        runs = [(n, None) for n in sizes] if cuda else [(n, k) for n in sizes for k in dict.fromkeys((1, args.threads))]
        for n, threads in runs:
            t, dt, failed, block = bench_warpanim(ch, n, dev, args.steps, implicit=not args.explicit_contact,
                                                  threads=threads)
            if not cuda and threads is None and block == 1:  # the default is one thread here: timed already
                continue
            mw = bench_mujoco_warp(mjm, n, dev, args.steps) if cuda else None
            ours = n * dt / t
            theirs = n * mw[1] / mw[0] if mw else None
            row = (f"| {label} | {n} | {block} | {t / n * 1e9:,.1f} | {ours:,.0f} | {failed} | "
                   + (f"{mw[0] / n * 1e9:,.1f} | {theirs:,.0f} | {ours / theirs:.2f}" if mw else "n/a | n/a | n/a")
                   + f" | {cpu_dt / cpu_t:,.0f} |")
            lines.append(row)
            print(row, flush=True)
    if cuda and args.block_dims:
        ch = wa.load_character("humanoid")
        dims = [int(b) for b in args.block_dims.split(",")]
        lines += ["", "warpanim humanoid, ns / char-step by CUDA threads per block:", "",
                  "| N | " + " | ".join(str(b) for b in dims) + " |", "|" + "---|" * (len(dims) + 1)]
        for n in sizes:
            t = [bench_warpanim(ch, n, dev, args.steps, block_dim=b, implicit=not args.explicit_contact)[0] / n * 1e9 for b in dims]
            lines.append(f"| {n} | " + " | ".join(f"{x:,.1f}" for x in t) + " |")
            print(lines[-1], flush=True)
    name = wp.get_device(dev).name if cuda else f"CPU ({os.cpu_count()} cores)"
    report("step", name, "step.py", argv,
           "warpanim at dt = 1 ms, MuJoCo Warp and MuJoCo at each model's timestep; chunks of "
           f"{args.steps} steps" + (", each one captured CUDA graph" if cuda else "") + ". char-s / s: simulated "
           "character-seconds per wall-clock second.", lines, not args.no_results)


if __name__ == "__main__":
    main()
