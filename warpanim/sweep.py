"""Parameter sweeps: ``wa.sweep(scene, spec, out_dir)`` and ``warpanim sweep SCENE``.

Every row of the design (variant x replicate, warpanim/sweep_spec.py) is one instance of the
swept character group. Rows run in batches of as many instances as fit the device's memory
(measured on a probe simulation) or ``spec.batch``; each finished batch is written to
``out_dir/batches/`` at once, so an interrupted or crashed sweep resumes where it stopped and
never runs a batch twice. The merged table has each row exactly once, in row order:

    variant, replicate, <one column per swept key>, status (done / failed / broken / running),
    stop_movement, stop_condition, stop_time (s), distance, path_length (m), com_height_min /
    _mean / _max / _final (m), muscle_peak, muscle_mean (strain, in [0, 1]), strain_rate_peak (share of
    the rise / fall rate), work (J)

written as ``outcomes.parquet`` (pyarrow) or ``outcomes.csv``, with ``summary.png`` (matplotlib)
and the printed summary. Backends: "local" runs the batches in this process, over one or
several devices (one thread each); "ray" runs them on a Ray cluster, one long-lived actor per
GPU or CPU worker (warpanim/sweep_ray.py).

A row's result does not depend on its batch: the scene's random draws (headings, variations,
pushes) are made once for all rows, and every instance starts where the group's first instance
stands (instances do not interact). A sweep simulates the swept group only, for the scene's
duration, with no frames recorded.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import sys
import threading
import time

import numpy as np

from .atomic import atomic_path
from .sweep_spec import SweepError, SweepSpec, check_sweep, parse_sweep, push_key

OUTCOMES = ("distance", "path_length", "com_height_min", "com_height_mean", "com_height_max", "com_height_final",
            "muscle_peak", "strain_rate_peak", "muscle_mean", "work")
MEMORY_SHARE = 0.5  # of the device's free memory a batch may take
CPU_BATCH = 1024  # most instances per batch on the CPU (a kernel runs on one thread there)


@dataclasses.dataclass
class SweepResult:
    table: dict  # column -> [R]
    path: pathlib.Path  # the outcome table
    plot: pathlib.Path | None
    wall_s: float
    ran_batches: int  # batches run now (the others were on disk)
    batches: int
    batch_size: int

    def summary(self) -> list[str]:
        return summarize(self.table)


class Plan:
    """A sweep's rows over a scene, ready to run in batches: the scene loaded once with one
    instance per row, the swept group and its pushes."""

    def __init__(self, scene_path, spec: SweepSpec, seed: int = 0):
        from .scene import load_scene
        self.scene_path, self.spec, self.seed = pathlib.Path(scene_path), spec, int(seed)
        self.scene = load_scene(self.scene_path, instances=spec.rows, seed=seed)
        self.group = check_sweep(spec, self.scene.groups, self.scene.pushes)
        self.pushes = [p for p in self.scene.pushes if p.group == self.group.name]
        self.design = spec.design()
        # per-row values computed for the whole design at once, then sliced: a transcendental
        # function could round differently on another slice of the same rows
        self._yaw = {a.key: np.stack([np.cos(y), np.sin(y), np.zeros_like(y)], 1) for a in spec.axes
                     if a.key.endswith(".yaw") for y in [np.radians(self.design[a.key].astype(float))]}

    def batch(self, rows: np.ndarray):
        """The group and pushes of these rows, with the swept values set."""
        g, d = self.group, self.design
        params = {k: v[rows] for k, v in g.params.items()}
        variation = {k: (v[rows] if v is not None else None) for k, v in g.variation.items()}
        R = self.spec.rows
        pushes = [dataclasses.replace(p, force=p.force[rows].copy(), at=np.broadcast_to(p.at, R)[rows],
                                      duration=np.broadcast_to(p.duration, R)[rows]) for p in self.pushes]
        from .compound import as_compound
        known = as_compound(g.movement).param_dict if g.movement is not None else {}
        for a in self.spec.axes:
            v, key = d[a.key][rows], a.key
            if key.startswith("params."):
                name = key[len("params."):]
                params[name] = known[name].resolve(v, len(rows))
            elif key.startswith("variation."):
                variation[key.split(".")[1]] = v.astype(float)
            else:
                k, field = push_key(key)
                p = pushes[k]
                f = np.linalg.norm(p.force, axis=1)
                if field == "force":
                    unit = np.divide(p.force, f[:, None], out=np.tile([1.0, 0, 0], (len(rows), 1)), where=f[:, None] > 0)
                    p.force = unit * v[:, None]
                elif field == "yaw":
                    p.force = f[:, None] * self._yaw[key][rows]
                else:
                    setattr(p, field, v.astype(float))
        group = dataclasses.replace(g, count=len(rows), offsets=np.repeat(g.offsets[:1], len(rows), 0),
                                    heading=g.heading[rows], variation=variation, params=params)
        return group, pushes

    def run_batch(self, rows: np.ndarray, device=None, batch_size: int | None = None) -> dict:
        """Simulate these rows; their outcome columns. batch_size: the sweep's batch size; every
        batch, the shorter last one included, then launches the step with the same CUDA block size,
        so the step compiles once per sweep (a new block size costs minutes of CUDA compilation)."""
        from .run import simulate_group
        from .scheduler import STATUS_NAMES
        from .simulation import default_block_dim
        group, pushes = self.batch(rows)
        block = default_block_dim(batch_size or len(rows), device)
        # one thread a batch: on the CPU the sweep runs its batches in threads of their own
        sim, sched = simulate_group(self.scene, group, pushes, device, outcomes=True, block_dim=block, threads=1)
        if sched is not None:
            sched.run(duration=self.scene.duration)
            status, stops = sched.status, sched.stops()
        else:
            sim.step(int(round(self.scene.duration / self.scene.dt)))
            status = np.where(sim.status == 0, 1, 3)
            stops = {"movement": np.full(len(rows), ""), "condition": np.where(
                status == 3, "non-finite or runaway state", ""), "time": np.full(len(rows), np.nan)}
        out = {"row": rows.astype(np.int64), "status": np.array(STATUS_NAMES)[status],
               "stop_movement": stops["movement"], "stop_condition": stops["condition"], "stop_time": stops["time"]}
        out.update(sim.outcomes())
        return out


def fit_batch(plan: Plan, device=None, workers: int = 1) -> int:
    """Instances per batch: spec.batch if set, else as many as fit MEMORY_SHARE of the device's
    free memory, from the bytes a probe simulation of this scene allocates per instance (on
    the CPU at most CPU_BATCH, and few enough that each of ``workers`` threads gets a batch)."""
    import warp as wp

    from ._warp import resolve_device
    from .run import simulate_group
    if plan.spec.batch:
        return min(plan.spec.batch, plan.spec.rows)
    dev = wp.get_device(resolve_device(device))
    sizes = []
    for n in (64, 128):
        sim, _ = simulate_group(plan.scene, *plan.batch(np.arange(n) % plan.spec.rows), dev, outcomes=True)
        sizes.append(sim.device_bytes())
    per = max((sizes[1] - sizes[0]) / 64, 1.0)
    free = dev.free_memory if dev.is_cuda else os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    n = int(MEMORY_SHARE * free / per)
    if not dev.is_cuda:
        n = min(n, CPU_BATCH, -(-plan.spec.rows // max(workers, 1)))
    return max(1, min(n, plan.spec.rows))


def sweep(scene_path, spec: SweepSpec, out_dir, backend: str = "local", devices=None, seed: int = 0,
          workers: int | None = None, progress: bool = True, out=None, ray_address=None) -> SweepResult:
    """Run a sweep into out_dir (see the module docstring): the table, the plot, the summary.
    devices: Warp devices for the local backend, one thread each (default ``default_devices()``)."""
    out = out or sys.stderr
    t0 = time.perf_counter()
    out_dir = pathlib.Path(out_dir)
    plan = Plan(scene_path, spec, seed)
    meta = {"scene": str(pathlib.Path(scene_path).resolve()), "seed": seed, "digest": spec.digest(),
            "spec": spec.to_dict(), "rows": spec.rows}
    done = _check_resume(out_dir, meta)
    devices = list(devices) if devices else default_devices()
    B = done["batch_size"] if done else fit_batch(plan, devices[0], len(devices))
    meta["batch_size"] = B
    with atomic_path(out_dir / "sweep.json") as tmp:
        tmp.write_text(json.dumps(meta, indent=1))
    starts = list(range(0, spec.rows, B))
    todo = [b for b in range(len(starts)) if not _batch_path(out_dir, b).is_file()]
    if progress:
        print(f"sweep: {spec.variants:,} variants x {spec.replicates} replicates = {spec.rows:,} rows in "
              f"{len(starts)} batches of {B:,}; {len(starts) - len(todo)} already done", file=out, flush=True)
    rows_of = lambda b: np.arange(starts[b], min(starts[b] + B, spec.rows))  # noqa: E731
    if backend == "local":
        _run_local(plan, todo, rows_of, B, out_dir, devices, progress, out, t0)
    elif backend == "ray":
        from .sweep_ray import run_ray
        run_ray(meta, todo, rows_of, out_dir, workers, progress, out, ray_address)
    else:
        raise SweepError(f"backend must be 'local' or 'ray', got {backend!r}")
    table = merge(out_dir, len(starts), plan)
    path = write_table(table, out_dir / "outcomes")
    plot = plot_summary(table, [a.key for a in spec.axes], out_dir / "summary.png")
    return SweepResult(table, path, plot, time.perf_counter() - t0, len(todo), len(starts), B)


def default_devices() -> list[str]:
    """The default device; on the CPU, one thread per core (Warp's CPU kernels release the GIL,
    so threads on the CPU device run side by side)."""
    import warp as wp

    from ._warp import resolve_device
    dev = resolve_device(None)
    return [dev] * (os.cpu_count() or 1) if not wp.get_device(dev).is_cuda else [dev]


def _check_resume(out_dir: pathlib.Path, meta: dict):
    """The saved sweep.json if out_dir holds batches of this same sweep; an error if of another."""
    f = out_dir / "sweep.json"
    if not f.is_file():
        return None
    old = json.loads(f.read_text())
    if (old.get("digest"), old.get("scene"), old.get("seed")) != (meta["digest"], meta["scene"], meta["seed"]):
        raise SweepError(f"{out_dir} holds another sweep (scene {old.get('scene')}, seed {old.get('seed')}, "
                         f"spec {old.get('digest')}); give another output folder or remove it")
    if meta["spec"]["batch"] and meta["spec"]["batch"] != old["batch_size"]:
        raise SweepError(f"{out_dir}: its batches hold {old['batch_size']} rows each, not {meta['spec']['batch']}; "
                         "resume with the same batch size or use another folder")
    return old


def _batch_path(out_dir: pathlib.Path, b: int) -> pathlib.Path:
    return out_dir / "batches" / f"b{b:06d}.npz"


def save_batch(out_dir: pathlib.Path, b: int, cols: dict):
    with atomic_path(_batch_path(out_dir, b)) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **cols)


def _run_local(plan, todo, rows_of, B, out_dir, devices, progress, out, t0):
    """The batches in this process: one thread per entry of devices (a device may appear
    several times), each taking the next batch."""
    lock, queue, errors, finished = threading.Lock(), list(todo), [], [0]

    def worker(dev):
        while True:
            with lock:
                if not queue or errors:
                    return
                b = queue.pop(0)
            try:
                save_batch(out_dir, b, plan.run_batch(rows_of(b), dev, B))
            except BaseException as e:  # stop the others; re-raised below
                errors.append(e)
                return
            with lock:
                finished[0] += 1
                if progress:
                    print(f"\rbatch {finished[0]} / {len(todo)}  {time.perf_counter() - t0:7.1f} s", end="",
                          file=out, flush=True)

    if len(devices) == 1:
        worker(devices[0])
    else:
        import warp as wp
        for d in set(devices):  # load every kernel module before the threads launch them
            wp.force_load(device=d)
        threads = [threading.Thread(target=worker, args=(d,)) for d in devices]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    if progress and todo:
        print(file=out)
    if errors:
        raise errors[0]


def merge(out_dir: pathlib.Path, nbatches: int, plan: Plan) -> dict:
    """Every batch's columns, in row order, beside the design; each row exactly once."""
    parts = []
    for b in range(nbatches):
        with np.load(_batch_path(out_dir, b), allow_pickle=False) as z:
            parts.append({k: z[k] for k in z.files})
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    order = np.argsort(cols["row"], kind="stable")
    if not np.array_equal(cols["row"][order], np.arange(plan.spec.rows)):
        raise SweepError(f"{out_dir}: the batches do not hold every row exactly once")
    table = {k: v for k, v in plan.design.items()}
    table.update({k: v[order] for k, v in cols.items() if k != "row"})
    return table


def write_table(table: dict, stem: pathlib.Path) -> pathlib.Path:
    """Parquet through pyarrow if it is installed, else CSV; written atomically."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pa = None
    if pa is not None:
        path = stem.with_suffix(".parquet")
        with atomic_path(path) as tmp:
            pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), tmp)
        return path
    import csv
    path = stem.with_suffix(".csv")
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(list(table))
            w.writerows(zip(*[np.asarray(v).tolist() for v in table.values()]))
    return path


def read_table(path) -> dict:
    """A table written by write_table, as {column: array}."""
    path = pathlib.Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq
        t = pq.read_table(path)
        return {k: t[k].to_numpy(zero_copy_only=False) for k in t.column_names}
    import csv
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    out = {}
    for k, col in zip(rows[0], zip(*rows[1:])):
        try:
            out[k] = np.array([float(x) for x in col])
        except ValueError:
            out[k] = np.array(col)
    return out


def influence(table: dict, keys: list[str]) -> list[tuple[str, float]]:
    """How much the share of done rows changes over each swept key (the range of the done
    share over up to 8 quantile bins of the key, or over its values), most influential first."""
    ok = table["status"] == "done"
    out = []
    for k in keys:
        v = np.asarray(table[k])
        uniq = np.unique(v)
        if len(uniq) < 2:
            out.append((k, 0.0))
            continue
        if len(uniq) <= 8 or v.dtype.kind not in "if":
            bins = np.searchsorted(uniq, v)
        else:
            bins = np.searchsorted(np.quantile(v, np.linspace(0, 1, 9)[1:-1]), v, side="right")
        rates = [ok[bins == b].mean() for b in np.unique(bins)]
        out.append((k, float(max(rates) - min(rates))))
    return sorted(out, key=lambda x: -x[1])


def summarize(table: dict) -> list[str]:
    keys = [k for k in table if k not in ("variant", "replicate", "status", "stop_movement", "stop_condition",
                                          "stop_time") and k not in OUTCOMES]
    n = len(table["status"])
    lines = [f"{n:,} rows: " + ", ".join(f"{int((table['status'] == s).sum()):,} {s}"
                                         for s in ("done", "failed", "broken", "running") if (table["status"] == s).any())]
    stopped = table["stop_condition"] != ""
    if stopped.any():
        why = np.char.add(np.char.add(table["stop_movement"][stopped].astype(str), " "),
                          table["stop_condition"][stopped].astype(str))
        u, c = np.unique(why, return_counts=True)
        for w, k in sorted(zip(u, c), key=lambda x: -x[1])[:5]:
            lines.append(f"  {k:,} x {w.strip()}")
    lines.append("influence on the done share: " + ", ".join(f"{k} {v:.2f}" for k, v in influence(table, keys)))
    for k in OUTCOMES:
        v = np.asarray(table[k], float)
        lines.append(f"  {k:17s} min {v.min():9.3f}  median {np.median(v):9.3f}  max {v.max():9.3f}")
    return lines


def plot_summary(table: dict, keys: list[str], path: pathlib.Path) -> pathlib.Path | None:
    """summary.png: the done share over the two most influential keys (or over the one key),
    and the distributions of four outcomes. None when matplotlib is not installed."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    ok = (table["status"] == "done").astype(float)
    top = [k for k, _ in influence(table, keys)][:2]
    fig, axes = plt.subplots(1, 5, figsize=(22, 4))
    ax = axes[0]
    numeric = [k for k in top if np.asarray(table[k]).dtype.kind in "if"]
    if len(numeric) == 2:
        x, y = (np.asarray(table[k], float) for k in numeric)
        h = ax.hexbin(x, y, C=ok, gridsize=12, reduce_C_function=np.mean, vmin=0, vmax=1, cmap="RdYlGn")
        fig.colorbar(h, ax=ax, label="done share")
        ax.set_xlabel(numeric[0])
        ax.set_ylabel(numeric[1])
    else:
        k = top[0]
        u = np.unique(table[k])
        ax.plot([str(x) for x in u] if np.asarray(u).dtype.kind not in "if" else u,
                [ok[table[k] == x].mean() for x in u], "o-")
        ax.set_xlabel(k)
        ax.set_ylabel("done share")
        ax.set_ylim(-0.05, 1.05)
    ax.set_title("success")
    for ax, k in zip(axes[1:], ("distance", "com_height_max", "muscle_mean", "work")):
        v = np.asarray(table[k], float)
        ax.hist([v[ok == 1], v[ok == 0]], bins=30, stacked=True, label=["done", "not done"],
                color=["tab:green", "tab:red"])
        ax.set_xlabel(k)
        ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80)
    plt.close(fig)
    return path


__all__ = ["SweepResult", "SweepSpec", "parse_sweep", "read_table", "sweep"]
