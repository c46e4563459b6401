"""What the benchmark scripts share: the timer and the results file."""

from __future__ import annotations

import datetime
import pathlib
import sys
import time

import mujoco
import warp as wp

RESULTS = pathlib.Path(__file__).with_name("RESULTS.md")


def timeit(fn, sync, min_time=0.3):
    """Seconds per call of fn: one warm-up call, then enough calls to fill min_time; best of 3."""
    fn()
    sync()
    reps, best = 1, float("inf")
    while True:
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        sync()
        dt = time.perf_counter() - t0
        if dt >= min_time / 3:
            break
        reps *= 2
    for _ in range(2):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        sync()
        best = min(best, time.perf_counter() - t0)
    return min(best, dt) / reps


def report(name: str, device: str, script: str, argv, about: str, lines: list[str], save: bool):
    """Print a results section (date, device, command, versions, table) and append it to RESULTS.md."""
    cmd = f"python benchmarks/{script} " + " ".join(argv if argv is not None else sys.argv[1:])
    text = (f"\n## {name}, {datetime.date.today()}, {device}\n\n`{cmd.strip()}`; warp {wp.config.version}, "
            f"mujoco {mujoco.__version__}. {about}\n\n" + "\n".join(lines) + "\n")
    print(text)
    if save:
        with RESULTS.open("a") as f:
            f.write(text)
