"""The ``warpanim`` command."""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="warpanim", description="Physics-based character animation at crowd "
                                "scale: keyframes, muscles and articulated dynamics on the GPU (NVIDIA Warp).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser("demo", help="simulate a batch of built-in humanoids and check the physics",
                          description="Simulate passive humanoids tumbling in free fall on the device and "
                          "check centre-of-mass motion and angular momentum against MuJoCo.")
    demo.add_argument("--instances", type=int, default=1024, help="number of humanoids (default 1024)")
    demo.add_argument("--duration", type=float, default=0.5, help="simulated time, s (default 0.5)")
    demo.add_argument("--dt", type=float, default=1e-3, help="time step, s (default 0.001)")
    demo.add_argument("--device", default=None, help="cpu or cuda:0 (default: CUDA if available, else CPU)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the random initial states")
    args = p.parse_args(argv)
    if args.command == "demo":
        if args.instances < 1 or args.duration <= 0 or args.dt <= 0:
            p.error("--instances must be >= 1, --duration and --dt > 0")
        from .demo import run_demo
        s = run_demo(args.instances, args.duration, args.dt, args.device, args.seed)
        return 0 if s["non_finite"] == 0 else 1
    return 2


if __name__ == "__main__":
    sys.exit(main())
