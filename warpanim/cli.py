"""The ``warpanim`` command: demo, run, validate, motions, sweep, extract, export, check."""

from __future__ import annotations

import argparse
import pathlib
import sys

HERE = pathlib.Path(__file__).parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="warpanim", description="Physics-based character animation at crowd "
                                "scale: keyframes, muscles and articulated dynamics on the GPU (NVIDIA Warp).",
                                epilog="Scene files: docs/scenes.md. Movement files: warpanim/movement_file.py.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser("demo", help="run the default scene; write out/demo.usda and out/demo.mp4",
                          description="Simulate the default scene (a crowd of humanoids raising their arms, "
                          "some pushed) and write out/demo.usda (UsdSkel) and out/demo.mp4 in the current folder.")
    demo.add_argument("--device", default=None, help="cpu or cuda:0 (default: CUDA if available, else CPU)")
    demo.add_argument("--no-video", action="store_true", help="skip the preview video")
    run = sub.add_parser("run", help="simulate a scene file and write its outputs",
                         description="Simulate a scene (see docs/scenes.md) and write the outputs it names: a "
                         "UsdSkel stage, raw trajectories (NPZ), BVH, a preview video. An invalid scene is refused "
                         "before any work. Exit status: 0 all instances fine, 1 some failed, 2 invalid scene.")
    run.add_argument("scene", help="scene file (TOML)")
    run.add_argument("--device", default=None, help="cpu or cuda:0 (default: CUDA if available, else CPU)")
    run.add_argument("--out", default=None, help="write the USD stage here instead (.usd, .usda or .usdc)")
    run.add_argument("--video", default=None, help="also render a preview video here (.mp4)")
    run.add_argument("--instances", type=int, default=None, help="instances per character group, instead of "
                     "the scene's counts")
    run.add_argument("--seed", type=int, default=0, help="added to every seed of the scene: another draw of its "
                     "random placement, variation and pushes (default 0)")
    run.add_argument("--frames", default=None, help="also write the preview's frames as PNG into this folder")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    val = sub.add_parser("validate", help="check a scene file; list every problem; exit 2 if any",
                         description="Check a scene file: every problem with its file, line, key, what is wrong "
                         "and what is allowed. Exit status 0 if the scene is valid, 2 if not.")
    val.add_argument("scene", help="scene file (TOML)")
    mot = sub.add_parser("motions", help="the motion library: list, or show one movement",
                         description="List the movements of the motion library (warpanim/motions), or show one: "
                         "its parameters (type, domain, default, unit), DOFs, conditions and nominal duration.")
    mot.add_argument("action", choices=["list", "show"])
    mot.add_argument("name", nargs="?", help="movement name (for show)")
    exp = sub.add_parser("export", help="re-export a saved result (NPZ) as USD or BVH",
                         description="Re-export trajectories saved by a run (output.npz) as a UsdSkel stage or "
                         "one instance as BVH, without simulating again.")
    exp.add_argument("result", help="the .npz a run wrote")
    exp.add_argument("--usd", default=None, help="stage to write (.usd, .usda, .usdc)")
    exp.add_argument("--bvh", default=None, help="BVH to write")
    exp.add_argument("--instance", type=int, default=0, help="instance for --bvh (default 0)")
    sw = sub.add_parser("sweep", help="run a scene over a parameter space; write an outcome table and a plot",
                        description="Run one character group of a scene over a parameter space (the scene's "
                        "[sweep] table and --param options; docs/sweeps.md): one instance per variant and "
                        "replicate, in batches that fit the device. Writes OUT/outcomes.parquet (or .csv without "
                        "pyarrow), OUT/summary.png and prints a summary. An interrupted sweep resumes from the "
                        "batches already in OUT. Exit status: 0 done, 2 invalid scene or sweep.")
    sw.add_argument("scene", help="scene file (TOML)")
    sw.add_argument("--param", action="append", default=[], metavar="KEY=SPEC",
                    help="a swept key and its values: lo:hi (random, lhs), lo:hi:steps (grid) or a,b,c; KEY is "
                    "params.NAME, variation.body_scale|mass_scale|strength_scale or push.force|yaw|at|duration")
    sw.add_argument("--method", choices=["grid", "random", "lhs"], default=None, help="default: the scene's, else grid")
    sw.add_argument("--samples", type=int, default=None, help="variants for random and lhs (default 64)")
    sw.add_argument("--replicates", type=int, default=None, help="runs per variant (default 1)")
    sw.add_argument("--seed", type=int, default=None, help="seed of the design (default 0)")
    sw.add_argument("--group", default=None, help="the character group swept (default: the first)")
    sw.add_argument("--batch", type=int, default=None, help="instances per batch (default: as many as fit)")
    sw.add_argument("--out", default=None, help="output folder (default out/<scene>_sweep)")
    sw.add_argument("--backend", choices=["local", "ray"], default="local")
    sw.add_argument("--devices", default=None, help="local backend: comma-separated Warp devices, e.g. "
                    "cuda:0,cuda:1 (default: the default device)")
    sw.add_argument("--workers", type=int, default=None, help="ray: actors (default one per GPU, else per CPU)")
    sw.add_argument("--ray-address", default=None, help="ray: the cluster to join (default: start a local one)")
    sw.add_argument("--quiet", action="store_true", help="no progress lines")
    ex = sub.add_parser("extract", help="turn a BVH clip into parametrised elementary movements",
                        description="Retarget a BVH clip onto a character (joint map: warpanim's own export, "
                        "or a map of <model>.retarget.toml such as cmu), cut it where contacts change or control "
                        "links reverse, choose per DOF the fewest keys within the tolerance, and write one "
                        "movement file per segment and a compound NAME.toml that runs them in sequence "
                        "(warpanim/extract.py).")
    ex.add_argument("clip", help="BVH file")
    ex.add_argument("--character", default="humanoid", help="built-in character or MJCF path (default humanoid)")
    ex.add_argument("--map", default=None, help="joint map: warpanim, cmu, mixamo, ... (default: warpanim if the "
                    "clip's joints are the character's bodies, else cmu)")
    ex.add_argument("--tolerance", default="2deg", help="largest spline error: 2deg, 0.03rad (default 2deg)")
    ex.add_argument("--out", required=True, help="output folder, e.g. motions/NAME/")
    ex.add_argument("--name", default=None, help="movement name (default: the clip's file stem)")
    ex.add_argument("--min-segment", type=float, default=0.3, help="shortest segment, s (default 0.3)")
    ex.add_argument("--device", default=None, help="cpu or cuda:0, for the retargeting IK")
    chk = sub.add_parser("check", help="check the dynamics: passive humanoids in free fall against physics",
                         description="Simulate passive humanoids tumbling in free fall on the device and check "
                         "centre-of-mass motion and angular momentum against MuJoCo.")
    chk.add_argument("--instances", type=int, default=1024, help="number of humanoids (default 1024)")
    chk.add_argument("--duration", type=float, default=0.5, help="simulated time, s (default 0.5)")
    chk.add_argument("--dt", type=float, default=1e-3, help="time step, s (default 0.001)")
    chk.add_argument("--device", default=None, help="cpu or cuda:0 (default: CUDA if available, else CPU)")
    chk.add_argument("--seed", type=int, default=0, help="seed of the random initial states")
    args = p.parse_args(argv)
    if args.command in ("run", "validate", "demo"):
        return _scene_command(args)
    if args.command == "motions":
        return _motions(args, p)
    if args.command == "export":
        return _export(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "extract":
        return _extract(args)
    if args.instances < 1 or args.duration <= 0 or args.dt <= 0:
        p.error("--instances must be >= 1, --duration and --dt > 0")
    from .check import run_check
    s = run_check(args.instances, args.duration, args.dt, args.device, args.seed)
    return 0 if s["non_finite"] == 0 else 1


def _scene_command(args) -> int:
    from .scene import SceneError, load_scene
    path = HERE / "scenes" / "demo.toml" if args.command == "demo" else args.scene
    try:
        scene = load_scene(path, getattr(args, "instances", None), getattr(args, "seed", 0))
    except SceneError as e:
        print("\n".join(e.problems), file=sys.stderr)
        print(f"{len(e.problems)} problem{'s' if len(e.problems) != 1 else ''} in {path}", file=sys.stderr)
        return 2
    if args.command == "validate":
        print(f"{path}: valid ({sum(g.count for g in scene.groups)} characters, {scene.duration:g} s)")
        return 0
    video = None
    if args.command == "demo":  # into ./out, not beside the installed scene
        scene.outputs = {"usd": pathlib.Path("out/demo.usda").resolve()}
        video = None if args.no_video else pathlib.Path("out/demo.mp4").resolve()
    else:
        for flag, ends in (("out", (".usd", ".usda", ".usdc")), ("video", (".mp4",))):
            v = getattr(args, flag)
            if v and not v.endswith(ends):
                print(f"--{flag} {v}: the file name must end in {' or '.join(ends)}", file=sys.stderr)
                return 2
        if args.out:
            scene.outputs["usd"] = pathlib.Path(args.out).resolve()
        video = args.video
    from .run import run
    result = run(scene, device=args.device, progress=not getattr(args, "quiet", False), video=video,
                 frames_dir=getattr(args, "frames", None))
    print("\n".join(result.summary()))
    return 0 if all(((r.status != 2) & (r.status != 3)).all() for r in result.results) else 1


def _motions(args, parser) -> int:
    from .compound import CompoundMovement
    from .motions import library
    lib = library()
    if args.action == "list":
        for name, m in lib.items():
            kind = "compound" if isinstance(m, CompoundMovement) else "elementary"
            print(f"{name:24s} {kind:10s} {m.doc}")
        return 0
    if args.name not in lib:
        from .suggest import did_you_mean
        print(f"no movement '{args.name}'" + did_you_mean(args.name or "", lib, "movements"), file=sys.stderr)
        return 2
    m = lib[args.name]
    print(f"{m.name}: {m.doc}")
    print("parameters:")
    w = max((len(p.name) for p in m.params), default=0)
    for p in m.params:
        print(f"  {p.name:{w}s} {p.type:7s} {p.describe_domain():16s} default {p.default!r} {p.unit}  {p.doc}")
    if isinstance(m, CompoundMovement):
        print("parts: " + ", ".join(n.path for n in m.nodes))
        for a, b, names in m.transitions:
            print(f"transition inserted between '{a}' and '{b}': {', '.join(names)}")
    else:
        import numpy as np
        print("DOFs: " + ", ".join(m.dofs))
        if m.limp:
            print("limp (muscles off from its start): " + ", ".join(m.limp))
        if m.swing:
            print("swing (lifted, their contact left out of inverse dynamics): " + ", ".join(m.swing))
        defaults = {p.name: np.atleast_1d(p.default) for p in m.params}
        print(f"nominal duration: {float(m.duration(defaults)[0]):g} s (defaults)")
        for role in ("initial", "intermediate", "final"):
            c = m.final_condition if role == "final" else getattr(m, role)
            print(f"{role} condition: {c if c is not None else 'none'}")
    return 0


def _sweep(args) -> int:
    from .scene import SceneError, load_scene
    from .sweep import sweep
    from .sweep_spec import SweepError, parse_sweep
    try:
        scene = load_scene(args.scene)
        overrides = {}
        for item in args.param:
            key, eq, spec = item.partition("=")
            if not eq or not key or not spec:
                raise SweepError(f"--param {item}: must be KEY=SPEC, e.g. params.depth=0.1:0.4:4")
            overrides[key.strip()] = spec.strip()
        spec = parse_sweep(scene.sweep or {}, f"{args.scene}: sweep", overrides, method=args.method,
                           samples=args.samples, seed=args.seed, replicates=args.replicates, group=args.group,
                           batch=args.batch)
        out_dir = pathlib.Path(args.out or f"out/{scene.name}_sweep")
        devices = args.devices.split(",") if args.devices else None
        res = sweep(args.scene, spec, out_dir, backend=args.backend, devices=devices, workers=args.workers,
                    progress=not args.quiet, ray_address=args.ray_address)
    except SceneError as e:
        print("\n".join(e.problems), file=sys.stderr)
        return 2
    except SweepError as e:
        print(str(e), file=sys.stderr)
        return 2
    print("\n".join(res.summary()))
    print(f"{res.table['status'].size:,} rows in {res.wall_s:.1f} s ({res.ran_batches} of {res.batches} batches of "
          f"{res.batch_size:,} run now); wrote {res.path}" + (f", {res.plot}" if res.plot else ""))
    return 0


def _extract(args) -> int:
    import re

    from .bvh import BVHError, read_bvh
    from .character import CharacterError, load_character
    from .extract import extract, parse_tolerance, write_movements
    from .retarget import load_map, retarget
    import numpy as np
    try:
        tol = parse_tolerance(args.tolerance)
        ch = load_character(args.character)
        clip = read_bvh(args.clip)
        skeleton = args.map or ("warpanim" if set(ch.body_names) <= set(clip.names) else "cmu")
        rt = retarget(clip, ch, load_map(ch, skeleton), device=args.device)
        segments = extract(rt.times, rt.q, ch, tol, min_segment=args.min_segment)
        name = args.name or re.sub(r"\W", "_", pathlib.Path(args.clip).stem)
        written = write_movements(segments, rt.times, rt.q, ch, name, args.out, pathlib.Path(args.clip).name, tol)
    except (BVHError, CharacterError, ValueError, OSError) as e:
        print(f"extract: {e}", file=sys.stderr)
        return 2
    print(f"{args.clip}: {len(rt.times)} frames retargeted onto '{ch.name}' (map {skeleton}, scale {rt.scale:.4g}, "
          f"largest IK error {rt.error.max() * 1000:.1f} mm)")
    for s, seg in zip(segments, written):
        print(f"  {seg.name}: frames {s.start}..{s.stop}, {sum(len(k[0]) for k in s.keys.values())} keys on "
              f"{len(s.keys)} DOFs, largest error {np.degrees(s.error):.2f} deg")
    print(f"  {written[-1].name}: the {len(segments)} parts in sequence")
    return 0


def _export(args) -> int:
    from .result import Result
    if not (args.usd or args.bvh):
        print("export: give --usd FILE and/or --bvh FILE", file=sys.stderr)
        return 2
    res = Result.load(args.result)
    if args.usd:
        from . import export_usd
        export_usd(res, args.usd)
        print(f"wrote {args.usd}")
    if args.bvh:
        from . import export_bvh
        export_bvh(res, args.bvh, instance=args.instance)
        print(f"wrote {args.bvh}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
