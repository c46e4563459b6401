"""Cold start: how long Warp takes to compile warpanim's kernels, with and without adjoints.

    python benchmarks/compile.py [--device cuda:0]

Each case runs in a fresh process with an empty kernel cache and times the first
``Simulation`` of the built-in humanoid (its constructor launches the step module's kernels,
so the time is the code generation and compilation of every module the step needs) and one
step after it. "as shipped": the kernels modules set ``enable_backward`` False; "with
adjoints": the same modules with Warp's default (True), the state before that change. For
scale, in the same run: MuJoCo compiling the same MJCF (``MjModel.from_xml_path``), which is
what a MuJoCo user waits for at start-up. Prints a table and appends it to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).parent))

CHILD = r"""
import json, sys, tempfile, time
import warp as wp
wp.config.kernel_cache_dir = tempfile.mkdtemp()
if sys.argv[2] == "adjoints":  # undo the modules' enable_backward = False
    set_options = wp.set_module_options
    wp.set_module_options = lambda options, module=None: set_options(
        dict(options, enable_backward=True), module or sys._getframe(1).f_globals["__name__"])
import warpanim as wa
ch = wa.load_character("humanoid")
t = time.perf_counter()
sim = wa.Simulation(ch, 4, device=sys.argv[1])
sim.step(1)
wp.synchronize_device(sys.argv[1])
print(json.dumps({"seconds": time.perf_counter() - t}))
"""


def cold(device, case):
    out = subprocess.run([sys.executable, "-c", CHILD, device, case], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["seconds"]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default=None)
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    import mujoco
    import warp as wp

    import warpanim as wa
    from warpanim._warp import resolve_device
    from report import report

    dev = resolve_device(args.device)
    shipped, adjoints = cold(dev, "shipped"), cold(dev, "adjoints")
    xml = pathlib.Path(wa.__file__).parent / "characters" / "humanoid.xml"
    t = time.perf_counter()
    mujoco.MjModel.from_xml_path(str(xml))
    mj = time.perf_counter() - t
    name = "CPU" if dev == "cpu" else wp.get_device(dev).name
    lines = ["| case | first Simulation + step, cold kernel cache |", "|---|---|",
             f"| warpanim, as shipped (enable_backward False) | {shipped:.1f} s |",
             f"| warpanim, with adjoints (Warp's default) | {adjoints:.1f} s |",
             f"| MuJoCo: MjModel.from_xml_path of the same MJCF | {mj:.3f} s |"]
    report("compile", name, "compile.py", argv, "Cold start of the built-in humanoid's simulation: Warp's code "
           "generation and compilation of the kernels the step needs, in a fresh process with an empty kernel "
           "cache (later runs load the cache).", lines, not args.no_results)


if __name__ == "__main__":
    main()
