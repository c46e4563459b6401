"""``wa.run(scene, device=None, progress=True)``: simulate a scene and write its outputs.

Each character group is its own Simulation (groups do not touch each other; several models
run side by side), driven by its script through a Scheduler, with the scene's contact,
gravity, placement, per-instance variation and pushes. Returns a SceneRun: ``results`` (one
``Result`` per group), ``summary()`` lines, and the paths written.
"""

from __future__ import annotations

import dataclasses
import pathlib
import sys
import time

import numpy as np

from .result import Result
from .rotations import about_z, qmul
from .scene import Scene, load_scene
from .scheduler import STATUS_NAMES, Scheduler
from .simulation import Simulation


@dataclasses.dataclass
class SceneRun:
    scene: Scene
    results: list
    wall_s: float
    written: list
    reasons: dict  # group -> {why: count}

    # DESIGN.md's result.q, .times, .status, .events: the groups' instances one after another
    times = property(lambda self: self.results[0].times, doc="[F] frame times, s")
    status = property(lambda self: np.concatenate([r.status for r in self.results]), doc="[N] all groups")

    @property
    def q(self) -> np.ndarray:
        """[F, N, nq] of all groups, if they share one model's nq (else use ``results``)."""
        if len({r.q.shape[2] for r in self.results}) != 1:
            raise ValueError("the groups have different models: read result.results[k].q per group")
        return np.concatenate([r.q for r in self.results], axis=1)

    @property
    def events(self) -> np.ndarray:
        """Scheduler events of all groups, instance numbers counted across groups."""
        out, base = [], 0
        for r in self.results:
            if r.events is not None and len(r.events):
                e = r.events.copy()
                e["instance"] += base
                out.append(e)
            base += r.num_instances
        return np.concatenate(out) if out else np.zeros(0, dtype=self.results[0].events.dtype
                                                        if self.results[0].events is not None else float)

    def summary(self) -> list[str]:
        out = []
        for r in self.results:
            counts = {name: int((r.status == k).sum()) for k, name in enumerate(STATUS_NAMES) if (r.status == k).any()}
            out.append(f"{r.name}: {r.num_instances} x {r.character.name}: "
                       + ", ".join(f"{v} {k}" for k, v in counts.items()))
            for why, n in sorted(self.reasons.get(r.name, {}).items(), key=lambda x: -x[1]):
                out.append(f"  {n} x {why}")
        out.append(f"wall time {self.wall_s:.1f} s; wrote " + (", ".join(map(str, self.written)) or "nothing"))
        return out


def run(scene, device=None, progress: bool = True, out=None, video=None, frames_dir=None) -> SceneRun:
    """Simulate every group of the scene in lockstep, chunk by chunk; write the outputs it
    names, and a preview video (``video`` path, or the scene's output.video) rendered while
    the simulation runs."""
    scene = scene if isinstance(scene, Scene) else load_scene(scene)
    out = out or sys.stderr
    t0 = time.perf_counter()
    sims, scheds = [], []
    for g in scene.groups:
        sim, sched = simulate_group(scene, g, [p for p in scene.pushes if p.group == g.name], device, scene.fps)
        sims.append(sim)
        scheds.append(sched)
    video = video or scene.outputs.get("video")
    preview = None
    if video is not None:
        from .render import Preview
        xy = np.concatenate([g.offsets[:, :2] for g in scene.groups]
                            + [np.asarray(b[0], float)[None, :2] for b in scene.contact.boxes])
        preview = Preview(video, scene.fps, [s.ch for s in sims], (xy.min(0) - 1, xy.max(0) + 1),
                          boxes=scene.contact.boxes, frames_dir=frames_dir)
    steps = int(round(scene.duration / scene.dt))
    chunk = max(1, int(round(0.1 / scene.dt)))
    total, fed = steps * sum(g.count for g in scene.groups), 0
    try:
        for k in range(0, steps, chunk):
            n = min(chunk, steps - k)
            for sim, sched in zip(sims, scheds):
                if sched is not None:
                    sched.run(duration=n * scene.dt)
                else:
                    sim.step(n)
            if preview is not None:
                frames = [s.frames(fed)[1] for s in sims]
                status = [sc.status if sc is not None else np.where(s.status == 0, 0, 3) for s, sc in zip(sims, scheds)]
                for f in range(len(frames[0])):
                    for gi in range(len(sims)):
                        preview.feed(gi, frames[gi][f], status[gi], last_group=gi == len(sims) - 1)
                fed += len(frames[0])
            if progress:
                rate = (k + n) * total / steps / max(time.perf_counter() - t0, 1e-9)
                print(f"\rt = {(k + n) * scene.dt:6.2f} / {scene.duration:.2f} s  {(k + n) / steps:4.0%}  "
                      f"{rate:,.0f} character-steps/s", end="", file=out, flush=True)
        if progress:
            print(file=out)
    except BaseException:
        if preview is not None:
            preview.__exit__(RuntimeError, None, None)
        raise
    results, reasons = [], {}
    for g, sim, sched in zip(scene.groups, sims, scheds):
        results.append(Result.from_simulation(sim, sched, name=g.name))  # no script: done unless broken
        if sched is not None:
            reasons[g.name] = sched.reasons()
    written = _write(scene, results)
    if preview is not None:
        preview.close()
        written.append(pathlib.Path(video))
    return SceneRun(scene, results, time.perf_counter() - t0, written, reasons)


def simulate_group(scene: Scene, g, pushes: list, device=None, fps=None, outcomes: bool = False,
                   block_dim: int | None = None, threads: int | None = None):
    """The Simulation of one character group (the scene's gravity, contact, dt; the group's
    variation, placement and heading; the given pushes; on the CPU, stepped in ``threads``
    threads, by default one per CPU) and its Scheduler (None without a script), ready to run."""
    ch = dataclasses.replace(g.character, gravity=np.asarray(scene.gravity, float), _device_models={})
    var = {k: v for k, v in g.variation.items() if v is not None}
    if var:
        ch = ch.with_variants(**var)
    sim = Simulation(ch, g.count, dt=scene.dt, device=device, fps=fps, contact=scene.contact, outcomes=outcomes,
                     block_dim=block_dim, threads=threads)
    q = sim.q.copy()
    if ch.free_root:
        q[:, 3:7] = qmul(about_z(g.heading), q[:, 3:7])
        q[:, :3] += g.offsets
    sim.set_state(q, np.zeros((g.count, ch.nv)))
    for p in pushes:
        sim.push(p.body, p.force, p.at, p.duration)
    sched = Scheduler(sim, g.movement, params=g.params, tick=scene.tick) if g.movement is not None else None
    return sim, sched


def _write(scene: Scene, results: list) -> list:
    from . import export_bvh, export_usd
    written = []
    o = scene.outputs
    if "usd" in o:
        export_usd(results, o["usd"], contact=scene.contact)
        written.append(o["usd"])
    if "npz" in o:
        for r in results:
            p = o["npz"] if len(results) == 1 else o["npz"].with_name(f"{o['npz'].stem}.{r.name}.npz")
            r.save(p)
            written.append(p)
    if "bvh" in o:
        i = o.get("bvh_instance", 0)
        if i >= results[0].num_instances:
            raise ValueError(f"output.bvh_instance {i}: the first group has {results[0].num_instances} instances")
        export_bvh(results[0], o["bvh"], instance=i)
        written.append(o["bvh"])
    return written
