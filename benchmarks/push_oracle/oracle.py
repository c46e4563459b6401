"""What any setting of the walk's terms reaches against a push: an oracle (an experiment, not a benchmark
of the library's code). docs/motions-log.md, "What any setting of the walk's terms reaches against 350 N".

    python benchmarks/push_oracle/oracle.py [--device cuda:0] [--dirs 0,45,...] [--phases 0,1]
        [--scales 0.85,1.0,1.15] [--force 350] [--n 64] [--iters 8] [--seed 0] [--no-results]

For each case (push direction in degrees, 0 forward and 90 left of the walk; gait phase, 0 the start
of the left swing and 1 its middle, out of capability.py's 4 per gait cycle; body scale), n copies of
one walk (stride 0.6 m, step 0.55 s, made similar to the scale as capability.py's gaits) are pushed
at the torso for 0.2 s in the third gait cycle, as capability.py pushes. From the push's start,
hooks in the walk set per copy 14 numbers and one switch:

* dx0..dx2, dy0..dy2: the footfall of the swing under way and of the next two moved forward
  (-0.8 to 0.8 m) and sideways (-0.5 to 0.5 m), times the body scale, ramped in over the first 30 %
  of each single support, not bounded by the walk's CROSS_MAX;
* boost, boost_T, lead: the walk's clock sped up by boost (0 to 2) for boost_T s (0.05 to 1), and
  allowed lead s (0 to 0.8) further ahead of the movement's time;
* the switch and hold_tau: the swing's correction after its touch-down held for all five joints,
  decaying over hold_tau s (0.05 to 1), or as the walk holds it (hip_abd, ankle_inv, 0.08 s);
* sway (-1.5 to 1.5) and kd (0 to 1.5): the walk's parameters of those names.

The cross-entropy method refines them per case: each iteration samples n settings about the case's
mean, keeps the best eighth by the time upright after the push's start (capability.py's upright
test, read every 0.1 s, capped at 3 s), and sets the next mean and spread from them. A setting
"stands" if it is still upright when the run ends, 3 s after the latest push of the run began (so
at least 3 s after its own). The walk's own setting is the second copy of the first
iteration ("as it is"). This is an open-loop search with the push known in advance: a bound on
what tuning the walk's terms per push can give, not on every controller.

The hooks are hooks.patch, applied to a copy of the installed warpanim made in a temporary folder
(the library itself has no hooks); the copy is what this script imports. The patch is made against
motions/walk.py, kernels/walk.py and kernels/legs.py as of 2026-12-24; if they change, it may no
longer apply, and the script says so. Appends its table to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import atexit
import importlib.util
import itertools
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).parent


def patched_library() -> pathlib.Path:
    """A temporary folder holding a copy of the installed warpanim with hooks.patch applied."""
    spec = importlib.util.find_spec("warpanim")
    if spec is None or spec.origin is None:
        sys.exit("push_oracle: warpanim is not installed (make install)")
    dest = pathlib.Path(tempfile.mkdtemp(prefix="warpanim-oracle-"))
    atexit.register(shutil.rmtree, dest, True)
    shutil.copytree(pathlib.Path(spec.origin).parent, dest / "warpanim",
                    ignore=shutil.ignore_patterns("__pycache__"))
    run = subprocess.run(["git", "apply", str(HERE / "hooks.patch")], cwd=dest, capture_output=True, text=True)
    if run.returncode:
        sys.exit(f"push_oracle: {HERE / 'hooks.patch'} does not apply to the installed warpanim "
                 f"(its walk changed since the patch was made; make the patch again):\n{run.stderr}")
    return dest


NAMES = [f"dx{k}" for k in range(3)] + [f"dy{k}" for k in range(3)] + ["boost", "boost_T", "lead", "hold_tau",
                                                                          "sway", "kd"]
BASE = dict(boost_T=0.5, hold_tau=0.3, sway=0.3, kd=0.3)  # the walk as it is (boost, lead, dx, dy: 0)
SPREAD = [0.25] * 3 + [0.15] * 3 + [0.5, 0.2, 0.2, 0.15, 0.4, 0.2]
LOW = [-0.8] * 3 + [-0.5] * 3 + [0.0, 0.05, 0.0, 0.05, -1.5, 0.0]
HIGH = [0.8] * 3 + [0.5] * 3 + [2.0, 1.0, 0.8, 1.0, 1.5, 1.5]
ELITE = 0.125


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cpu")
    p.add_argument("--dirs", default="0,45,90,135,180,225,270,315", help="push directions, deg")
    p.add_argument("--phases", default="0,1", help="gait phases, of capability.py's 4 per cycle")
    p.add_argument("--scales", default="0.85,1.0,1.15", help="body scales")
    p.add_argument("--force", type=float, default=350.0, help="N, for 0.2 s")
    p.add_argument("--stride", type=float, default=0.6)
    p.add_argument("--step", type=float, default=0.55)
    p.add_argument("--n", type=int, default=64, help="copies per case and iteration")
    p.add_argument("--iters", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)

    hooked = patched_library()
    sys.path.insert(0, str(hooked))
    sys.path.insert(0, str(HERE.parent))
    import warp as wp
    wp.config.quiet = True
    import capability as cap
    import warpanim as wa
    from report import report
    assert pathlib.Path(wa.__file__).is_relative_to(hooked), wa.__file__  # the patched copy
    from warpanim._warp import resolve_device

    dev = resolve_device(args.device)
    cases = list(itertools.product([float(x) for x in args.dirs.split(",")], [int(x) for x in args.phases.split(",")],
                                   [float(x) for x in args.scales.split(",")]))
    C, m = len(cases), args.n
    n = C * m
    case = np.repeat(np.arange(C), m)
    dirs, phases, scales = (np.array([c[k] for c in cases])[case] for k in range(3))
    rng = np.random.default_rng(args.seed)
    lib = cap.library()
    walk = lib["walk"]
    ch = wa.load_character("humanoid").with_variants(body_scale=scales)
    start = cap.push_start(scales, args.step * np.sqrt(scales), phases)
    ang = np.radians(dirs)
    base = np.array([BASE.get(k, 0.0) for k in NAMES])
    mu, sd = np.repeat(base[None], C, 0), np.repeat(np.array(SPREAD)[None], C, 0)
    p_hold = np.full(C, 0.5)
    t_end = float(cap.TICK * np.ceil((start.max() + cap.AFTER_S) / cap.TICK))

    def upright_for(X, H):
        """s upright after the push's start [n] (at most AFTER_S) and whether still upright at the run's end
        [n], for settings X [n, 14] and switches H [n]."""
        sim = wa.Simulation(ch, n, device=dev, contact=cap.CONTACT)
        sim.set_state(cap.set_down(ch, ch.rest_pose(), cap.STANDING_DEPTH), np.zeros((n, ch.nv)))
        sched = wa.Scheduler(sim, lib["walk_steps"], tick=cap.TICK, params={
            "steps": np.full(n, 12), "stride": args.stride * scales, "step": args.step * np.sqrt(scales)})
        sim.push("torso", args.force * np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1), start, cap.PUSH_S)
        col = lambda k: X[:, NAMES.index(k)]  # noqa: E731
        walk.oracle = dict(t_push=start, dx=X[:, :3], dy=X[:, 3:6], boost=col("boost"), boost_T=col("boost_T"),
                           lead=col("lead"), hold_all=H, hold_tau=col("hold_tau"), ramp=0.3, sway=col("sway"),
                           kd=col("kd"))
        t = float(cap.TICK * np.floor(start.min() / cap.TICK))
        sched.run(duration=t)
        fall = np.full(n, np.inf)
        while t < t_end - 1e-9:
            sched.run(duration=0.1)
            t += 0.1
            fall[~cap.upright(sim) & ~np.isfinite(fall)] = t
        return np.minimum(fall - start, cap.AFTER_S), np.isinf(fall)

    as_is = np.zeros(C)
    best, stood_max, stood_last = np.zeros(C), np.zeros(C), np.zeros(C)
    t0 = time.perf_counter()
    for it in range(args.iters):
        X = np.clip(mu[case] + sd[case] * rng.standard_normal((n, len(NAMES))), LOW, HIGH)
        H = rng.random(n) < p_hold[case]
        first = np.arange(C) * m
        X[first], H[first] = mu, p_hold >= 0.5  # each case's mean
        if it == 0:
            X[first + 1], H[first + 1] = base, False  # the walk as it is
        f, up = upright_for(X, H)
        f = f.reshape(C, m)
        if it == 0:
            as_is = f[:, 1].copy()
        stood = up.reshape(C, m).mean(1)
        stood_max, stood_last, best = np.maximum(stood_max, stood), stood, np.maximum(best, f.max(1))
        k = max(2, int(round(ELITE * m)))
        for c in range(C):
            e = np.argsort(-f[c], kind="stable")[:k] + c * m
            mu[c], sd[c] = X[e].mean(0), np.maximum(X[e].std(0), 0.02)
            p_hold[c] = np.clip(H[e].mean(), 0.05, 0.95)
        print(f"iteration {it + 1} of {args.iters}: {time.perf_counter() - t0:.0f} s; cases with a setting that "
              f"stands so far: {int((stood_max > 0).sum())} of {C}", flush=True)

    lines = ["| push (deg) | phase | scale | as it is: upright (s) | best found: upright (s) | "
             "copies standing, most in one iteration | in the last |", "|" + "---|" * 7]
    for c, (d, ph, s) in enumerate(cases):
        lines.append(f"| {d:g} | {ph} | {s:g} | {as_is[c]:.1f} | {best[c]:.1f} | {stood_max[c]:.1%} | "
                     f"{stood_last[c]:.1%} |")
    saved = int((stood_max > 0).sum())
    name = wp.get_device(dev).name if wp.get_device(dev).is_cuda else "CPU"
    report("push oracle", name, "push_oracle/oracle.py", argv,
           f"{args.force:g} N x {cap.PUSH_S:g} s at the torso; gait stride {args.stride:g} m, step {args.step:g} s "
           f"(made similar to each scale); {m} copies per case, {args.iters} iterations of the cross-entropy method "
           f"over the walk's terms from the push's start (the script's docstring). A setting stands if upright "
           f"at the run's end, {cap.AFTER_S:g} s after the latest push began. Cases with a setting that stands: "
           f"{saved} of {C}. The peer is the walk as it is, in the same run.", lines, not args.no_results)


if __name__ == "__main__":
    main()
