"""The Ray backend of sweeps (``warpanim sweep --backend ray``).

One long-lived actor per GPU of the cluster (or, without GPUs, per CPU): each loads the scene
and the design once, so Warp's kernels and the CUDA context are set up once per worker, then
runs batch after batch. The driver hands out batches, writes each result to disk as it comes
back (warpanim/sweep.py), and when an actor dies (its node lost, its process killed) puts the
batch back in the queue and starts a new actor in its place; a batch is tried at most
MAX_TRIES times. An error in the simulation itself is not retried: it is raised.

For tests, WARPANIM_SWEEP_FAULT="BATCH:MARKER" makes the worker that starts batch BATCH exit
at once if the file MARKER does not exist yet (creating it), which kills the actor mid-sweep.
"""

from __future__ import annotations

import os
import pathlib
import time

import numpy as np

MAX_TRIES = 3


class SweepWorker:
    def __init__(self, meta: dict):
        import ray

        from .sweep import Plan
        from .sweep_spec import SweepSpec
        self.plan = Plan(meta["scene"], SweepSpec.from_dict(meta["spec"]), meta["seed"])
        self.batch_size = meta["batch_size"]
        self.device = "cuda:0" if ray.get_gpu_ids() else "cpu"  # Ray sets CUDA_VISIBLE_DEVICES per actor

    def run(self, b: int, start: int, stop: int) -> dict:
        fault = os.environ.get("WARPANIM_SWEEP_FAULT", "")
        if fault and int(fault.split(":", 1)[0]) == b:
            marker = pathlib.Path(fault.split(":", 1)[1])
            if not marker.exists():
                marker.touch()
                os._exit(1)
        return self.plan.run_batch(np.arange(start, stop), self.device, self.batch_size)


def run_ray(meta, todo, rows_of, out_dir, workers, progress, out, address=None):
    import ray
    from ray.exceptions import ActorDiedError, ActorUnavailableError, RayActorError, WorkerCrashedError

    from .sweep import save_batch
    from .sweep_spec import SweepError
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    res = ray.cluster_resources()
    gpus = int(res.get("GPU", 0))
    n = workers or gpus or max(1, int(res.get("CPU", 1)))
    fault = os.environ.get("WARPANIM_SWEEP_FAULT")
    actor = ray.remote(num_gpus=1 if gpus else 0, num_cpus=0 if gpus else 1, max_restarts=0)(SweepWorker)
    if fault:
        actor = actor.options(runtime_env={"env_vars": {"WARPANIM_SWEEP_FAULT": fault}})
    idle = [actor.remote(meta) for _ in range(min(n, len(todo)))]
    queue, tries, pending, finished, t0 = list(todo), {b: 0 for b in todo}, {}, 0, time.perf_counter()
    while queue or pending:
        while queue and idle:
            a, b = idle.pop(), queue.pop(0)
            rows = rows_of(b)
            pending[a.run.remote(b, int(rows[0]), int(rows[-1]) + 1)] = (a, b)
        (ready,), _ = ray.wait(list(pending), num_returns=1)
        a, b = pending.pop(ready)
        try:
            cols = ray.get(ready)
        except (ActorDiedError, ActorUnavailableError, RayActorError, WorkerCrashedError) as e:
            tries[b] += 1
            if tries[b] >= MAX_TRIES:
                raise SweepError(f"batch {b}: its worker died {tries[b]} times; last: {e}") from None
            if progress:
                print(f"\nbatch {b}: worker lost ({type(e).__name__}); retrying on a new worker", file=out, flush=True)
            queue.insert(0, b)
            ray.kill(a)
            idle.append(actor.remote(meta))
            continue
        save_batch(out_dir, b, cols)
        idle.append(a)
        finished += 1
        if progress:
            print(f"\rbatch {finished} / {len(todo)}  {time.perf_counter() - t0:7.1f} s", end="", file=out, flush=True)
    if progress and todo:
        print(file=out)
    for a in idle:
        ray.kill(a)
