"""``Scheduler``: runs a movement (elementary or compound) for every instance of a Simulation.

    sched = wa.Scheduler(sim, movement, params={"depth": np.linspace(0.1, 0.5, N)}, tick=None)
    sched.run()                      # until every instance is done or stopped (or ``duration`` s)
    sched.status                     # [N] RUNNING, DONE, FAILED (a condition), BROKEN (non-finite state)
    sched.events                     # structured array: instance, step, time, node, kind
    sched.log(i), sched.why(i)       # instance i's events as readable lines; why it stopped

Conditions are evaluated on the device every step and latched with the step at which they
held (kernels/conditions.py). Between chunks of steps the scheduler reads the latches once
and, for the instances whose latches changed only, vectorised over them (no Python loop over
instances):
* a failed initial or intermediate condition: the device has already frozen the instance;
  it is marked FAILED with the movement, the condition and the time;
* a final condition held: the movement ends at the latched step; the movements waiting for
  it start once their other constraints are met: their ``keys`` run once for all instances
  that start them now, and the new splines and condition numbers are uploaded for those rows.
Start times that depend only on known events (start-start delays, gaps after an end) end a
chunk exactly there, so such starts happen at their step whatever the tick. A start that
waits for an end with no gap happens at the first tick after the end (the next step with
tick = dt, the default for small batches).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .compound import as_compound
from .conditions import Elapsed, compile_condition, leaf_values
from .kernels.conditions import Programs, Slots, set_lift_kernel, set_slots_kernel
from .movement import MovementError, MovementState
from .params import resolve_params

RUNNING, DONE, FAILED, BROKEN = 0, 1, 2, 3
STATUS_NAMES = ("running", "done", "failed", "broken")
EVENT_KINDS = ("start", "end", "fail", "broken", "done")
EVENT_DTYPE = np.dtype([("instance", np.int32), ("step", np.int64), ("time", np.float64), ("node", np.int32),
                        ("kind", np.int8)])
PENDING, ACTIVE, ENDED = 0, 1, 2
SMALL_BATCH = 256  # instances up to which the default tick is every step
LARGE_TICK = 0.02  # s: the default tick of larger batches of keyed movements (benchmarks/scheduler.py)
# s: the default tick of larger batches whose movement has a feedback part (keys recomputed from the state
# at every tick): the library's are made and measured at it (benchmarks/capability.py). At 20 ms their
# balance suffers: of 256 humanoids (CPU) after 1 s of stand, 91.4 % land a jump and stand against 100 %,
# 94 % stay up through a side step against 100 % (docs/motions-log.md, "The scheduler's tick")
FEEDBACK_TICK = 0.01


class Scheduler:
    """See the module docstring. tick: s of simulated time between scheduler ticks (None:
    every step for up to 256 instances, else 10 ms if a part of the movement is a feedback
    movement, 20 ms if none is)."""

    def __init__(self, sim, movement, params: dict | None = None, tick: float | None = None):
        self.sim, self.ch = sim, sim.ch
        self.movement = c = as_compound(movement)
        N, ch = sim.n, sim.ch
        for node in c.nodes:
            node.movement.check(ch)
        self.params = resolve_params(c.param_dict, params, N, f"movement '{c.name}'")
        self.node_params = c.node_params(self.params, N)
        if tick is None:
            feedback = any(node.movement.feedback for node in c.nodes)
            tick = sim.dt if N <= SMALL_BATCH else FEEDBACK_TICK if feedback else LARGE_TICK
        self.tick_steps = max(1, int(round(tick / sim.dt)))
        self._compile()
        nn = len(c.nodes)
        self.node_state = np.zeros((N, nn), np.int8)
        self.start_step = np.full((N, nn), -1, np.int64)
        self.end_step = np.full((N, nn), -1, np.int64)
        self.status = np.zeros(N, np.int8)
        self.slot_node = np.full((N, c.ntracks), -1, np.int32)
        self._fail_initial = np.zeros(N, bool)
        self._memo = [{} for _ in c.nodes]  # per node: what its feedback movement keeps across ticks (MovementState.memo)
        self._writes = []  # slot writes of the current tick
        self._lifts = []  # and writes of what feedback movements lift
        self._events = []
        self._deps = [([(a, g) for a, b2, g in c.after_end if b2 == b], [(a, d) for a, b2, d in c.after_start if b2 == b])
                      for b in range(nn)]
        self._dependents = [sorted({b for a2, b, _ in c.after_end + c.after_start if a2 == a}) for a in range(nn)]
        self._due = np.full((N, nn), -1, np.int64)  # step at which a pending node may start, -1 unknown
        for b in range(nn):
            if not self._deps[b][0] and not self._deps[b][1]:
                self._due[:, b] = sim.steps
        self._timers = {sim.steps: [np.arange(N)]}  # step -> rows that have a node due then

    # --------------------------------------------------------------------------- compiling

    def _compile(self):
        ch, sim, c = self.ch, self.sim, self.movement
        groups, ops, node_prog, self._leaves = [], [], [], []
        lift = np.zeros((len(c.nodes), max(len(ch.support_point_names), 1)), np.int32)
        for b, node in enumerate(c.nodes):
            m, rng, leaves = node.movement, [], []
            for g in m.swing:  # names checked by m.check
                lift[b, ch.support_group(g)] = 1
            for cond in (m.initial, m.intermediate, m.final_condition):
                try:
                    prog, lv = compile_condition(cond, ch, groups, len(leaves))
                except (ValueError, KeyError) as e:
                    raise MovementError(f"movement '{m.name}' ({node.path}): {e.args[0]}") from None
                rng += [len(ops), len(ops) + len(prog)]
                ops += prog
                leaves += lv
            node_prog.append(rng)
            self._leaves.append(leaves)
        dev, N = sim.device, sim.n
        L = max(1, max(len(lv) for lv in self._leaves))
        pts = [ch.support_group(g) for g in groups]
        i32 = lambda a: wp.array(np.asarray(a, np.int32).reshape(-1) if len(a) else np.zeros(1, np.int32),  # noqa
                                 dtype=int, device=dev)
        pr = Programs()
        ops = np.array(ops, np.int32).reshape(-1, 3)
        pr.op, pr.arg, pr.leaf = i32(ops[:, 0]), i32(ops[:, 1]), i32(ops[:, 2])
        pr.node_prog = wp.array(np.array(node_prog, np.int32), dtype=int, device=dev)
        pr.group_start = i32(np.cumsum([0] + [len(p) for p in pts]))
        pr.group_pts = i32(np.concatenate(pts) if pts else [])
        pr.lift = wp.array(lift, dtype=int, device=dev)
        sl = Slots()
        T = c.ntracks
        sl.node = wp.full((N, T), -1, dtype=int, device=dev)
        sl.start, sl.fresh, sl.latch = (wp.zeros((N, T), dtype=int, device=dev) for _ in range(3))
        sl.leaf = wp.zeros((N, T, L), dtype=wp.vec2, device=dev)
        sl.lift = wp.zeros((N, T, lift.shape[1]), dtype=int, device=dev)
        self._L, self._sl, self._pr = L, sl, pr
        self._latch_host = wp.empty((N, T), dtype=int, device="cpu", pinned=wp.get_device(dev).is_cuda)
        self._status_host = wp.empty(N, dtype=int, device="cpu", pinned=wp.get_device(dev).is_cuda)
        sim.attach_movements(pr, sl)

    # ----------------------------------------------------------------------------- running

    @property
    def running(self) -> np.ndarray:
        return self.status == RUNNING

    def run(self, duration: float | None = None, max_duration: float = 600.0):
        """Step until every instance is done or stopped, or for ``duration`` s; with no duration,
        at most ``max_duration`` s (the instances still running then stay RUNNING)."""
        sim = self.sim
        limit = sim.steps + int(round((duration if duration is not None else max_duration) / sim.dt))
        while True:
            self._tick()
            if sim.steps >= limit or (duration is None and not self.running.any()):
                break
            n = min(self.tick_steps, limit - sim.steps)
            if self._timers:  # end the chunk where a known start is due
                n = min(n, min(self._timers) - sim.steps)
            sim.step(max(n, 1))
        return self

    def _tick(self):
        sim, now = self.sim, self.sim.steps
        wp.copy(self._latch_host, self._sl.latch)
        wp.copy(self._status_host, sim._st.status)
        wp.synchronize_device(sim.device)
        latch, dev_status = self._latch_host.numpy(), self._status_host.numpy()
        broken = np.nonzero((dev_status == 1) & self.running)[0]
        if len(broken):
            self.status[broken] = BROKEN
            self._log(broken, now, -1, "broken")
        rows, slots = np.nonzero(latch)
        touched = rows
        if len(rows):
            kind, step = latch[rows, slots] & 3, latch[rows, slots] >> 2
            nodes = self.slot_node[rows, slots]
            self._clear(rows, slots)
            ok = kind == 1
            self.node_state[rows[ok], nodes[ok]] = ENDED
            self.end_step[rows[ok], nodes[ok]] = step[ok]
            self._log_each(rows[ok], step[ok], nodes[ok], "end")
            bad = rows[~ok]
            self.status[bad] = FAILED
            self._log_each(bad, step[~ok], nodes[~ok], "fail")
            self._fail_initial[bad] = kind[~ok] == 3
            self._update_due(np.unique(rows[ok]), np.unique(nodes[ok]), now)
        due = [r for step in sorted(k for k in self._timers if k <= now) for r in self._timers.pop(step)]
        if due:
            self._start_due(np.unique(np.concatenate(due)), now)
        if len(touched):
            finished = np.unique(touched)
            finished = finished[self.running[finished] & (self.node_state[finished] == ENDED).all(1)]
            if len(finished):
                self.status[finished] = DONE
                self._log(finished, now, -1, "done")
        self._feedback(now)
        self._flush_slots()
        for rows, slot, pts in self._lifts:
            wp.launch(set_lift_kernel, dim=pts.shape, device=self.sim.device, inputs=[
                self._sl, wp.array(rows.astype(np.int32), dtype=int, device=self.sim.device), slot,
                wp.array(pts, dtype=int, device=self.sim.device)])
        self._lifts = []

    def _update_due(self, rows, nodes, now):
        """Recompute the due step of the nodes that depend on ``nodes``, for ``rows``; rows with
        a node due later get a timer."""
        if not len(rows):
            return
        dt = self.sim.dt
        for b in sorted({d for a in nodes for d in self._dependents[a]}):
            after_end, after_start = self._deps[b]
            due = np.zeros(len(rows), np.int64)
            known = np.ones(len(rows), bool)
            for a, gap in after_end:
                e = self.end_step[rows, a]
                known &= e >= 0
                due = np.maximum(due, e + int(round(gap / dt)))
            for a, delay in after_start:
                s = self.start_step[rows, a]
                known &= s >= 0
                due = np.maximum(due, s + int(round(delay / dt)))
            self._due[rows, b] = np.where(known, due, -1)
            for step in np.unique(due[known]):
                self._timers.setdefault(max(int(step), now), []).append(rows[known & (due == step)])

    def _start_due(self, rows, now):
        """Start every pending node of ``rows`` that is due now; starts that make others due now
        are followed by theirs."""
        while True:
            due = self._due[rows]
            ready = (self.node_state[rows] == PENDING) & (due >= 0) & (due <= now) & self.running[rows, None]
            rows = rows[ready.any(1)]
            if not len(rows):
                return
            ready = ready[ready.any(1)]
            q, qd, support, time = self.sim.rows_state(rows)
            started = []
            for b in np.nonzero(ready.any(0))[0]:
                sel = np.nonzero(ready[:, b])[0]
                self._start(int(b), rows[sel], q[sel], qd[sel], support[sel], time[sel], now)
                started.append(int(b))
            self._update_due(rows, started, now)
            now_due = self._timers.pop(now, [])
            if not now_due:
                return
            rows = np.unique(np.concatenate(now_due))

    def _start(self, b, rows, q, qd, support, time, now):
        node = self.movement.nodes[b]
        m, n = node.movement, len(rows)
        params = {k: v[rows] for k, v in self.node_params[b].items()}
        state = MovementState(self.ch, q, qd, support, time, rows, self._memo[b], self.sim.device, self.sim.n)
        keys = self._keys(node, np.zeros(n), state, params)
        self.sim.upload_keys(rows, keys, owner=f"movement '{node.path}'")
        self._lift(node, np.zeros(n), state, params)
        if m.limp:
            self.sim.relax(m.limp, rows)
        env = dict(params, duration=np.asarray(m.duration(params), float))
        lv = leaf_values(self._leaves[b], self.ch, env, env["duration"], n)
        for j, leaf in enumerate(self._leaves[b]):  # elapsed intervals in whole steps
            if isinstance(leaf, Elapsed):
                lv[:, j, 0] = np.ceil(lv[:, j, 0] / self.sim.dt - 1e-6)
                lv[:, j, 1] = np.floor(lv[:, j, 1] / self.sim.dt + 1e-6)
        self._set_slots(rows, np.full(n, node.slot), np.full(n, b), lv)
        self.slot_node[rows, node.slot] = b
        self.node_state[rows, b] = ACTIVE
        self.start_step[rows, b] = now
        self._log(rows, now, b, "start")

    def _keys(self, node, t, state, params):
        try:
            keys = node.movement.keys(t, state, params)
        except MovementError:
            raise
        except Exception as e:
            raise MovementError(f"movement '{node.path}': keys() failed: {type(e).__name__}: {e}") from e
        extra = [d for d in keys if d not in node.movement.dofs]
        if extra:
            raise MovementError(f"movement '{node.path}': keys for '{extra[0]}', which is not among its DOFs "
                                f"{list(node.movement.dofs)}")
        return keys

    def _feedback(self, now):
        """Movements with feedback = True recompute their keys from the state at every tick."""
        for b, node in enumerate(self.movement.nodes):
            if not node.movement.feedback:
                continue
            rows = np.nonzero((self.node_state[:, b] == ACTIVE) & self.running & (self.start_step[:, b] < now))[0]
            if not len(rows):
                continue
            params = {k: v[rows] for k, v in self.node_params[b].items()}
            t = (now - self.start_step[rows, b]) * self.sim.dt
            state = MovementState.of_simulation(self.sim, rows, self._memo[b])
            keys = self._keys(node, t, state, params)
            self.sim.upload_keys(rows, keys, owner=f"movement '{node.path}'")
            self._lift(node, t, state, params)

    def _lift(self, node, t, state, params):
        """Queue what a movement whose swing alternates (``lifted``) lifts now."""
        m = node.movement
        if not m.swing:
            return
        try:
            mask = m.lifted(t, state, params)
        except Exception as e:
            raise MovementError(f"movement '{node.path}': lifted() failed: {type(e).__name__}: {e}") from e
        if mask is None:
            return
        mask, n = np.asarray(mask, bool), len(state.rows)
        if mask.shape != (n, len(m.swing)):
            raise MovementError(f"movement '{node.path}': lifted() must return [{n}, {len(m.swing)}] "
                                f"(instances, swing groups {list(m.swing)}), got {list(mask.shape)}")
        pts = np.zeros((n, self._sl.lift.shape[2]), np.int32)
        for j, g in enumerate(m.swing):
            pts[:, self.ch.support_group(g)] |= mask[:, j:j + 1]
        self._lifts.append((state.rows, node.slot, pts))

    def _clear(self, rows, slots):
        self._set_slots(rows, slots, np.full(len(rows), -1), np.zeros((len(rows), self._L, 2)))
        self.slot_node[rows, slots] = -1

    def _set_slots(self, rows, slots, nodes, leaf):
        """Queue slot writes; ``_flush_slots`` sends a tick's writes in one launch."""
        full = np.zeros((len(rows), self._L, 2), np.float32)
        full[:, :leaf.shape[1]] = leaf
        self._writes.append((rows, slots, nodes, full))

    def _flush_slots(self):
        if not self._writes:
            return
        rows, slots, nodes, leaf = (np.concatenate(a) for a in zip(*self._writes))
        self._writes = []
        key = (rows * self.movement.ntracks + slots)[::-1]  # the last write to a slot wins
        _, last = np.unique(key, return_index=True)
        keep = len(rows) - 1 - last
        dev = self.sim.device
        ints = np.concatenate([rows[keep], slots[keep], nodes[keep]]).astype(np.int32)
        wp.launch(set_slots_kernel, dim=len(keep), device=dev, inputs=[
            self._sl, self._pr, self.sim._st.nstep, wp.array(ints, dtype=int, device=dev),
            wp.array(leaf[keep], dtype=wp.vec2, device=dev)])

    # ----------------------------------------------------------------------------- events

    def _log(self, rows, step, node, kind):
        self._log_each(rows, np.broadcast_to(step, len(rows)), np.broadcast_to(node, len(rows)), kind)

    def _log_each(self, rows, steps, nodes, kind):
        if len(rows):
            e = np.zeros(len(rows), EVENT_DTYPE)
            e["instance"], e["step"], e["node"] = rows, steps, nodes
            e["time"] = e["step"] * self.sim.dt
            e["kind"] = EVENT_KINDS.index(kind)
            self._events.append(e)

    @property
    def events(self) -> np.ndarray:
        """Every event, ordered by instance then step: instance, step, time (s), node (index into
        ``movement.nodes``, -1 for the instance as a whole), kind (index into EVENT_KINDS)."""
        if not self._events:
            return np.zeros(0, EVENT_DTYPE)
        e = np.concatenate(self._events)
        return e[np.lexsort((np.arange(len(e)), e["step"], e["instance"]))]

    def log(self, i: int) -> list[str]:
        """Instance i's events as lines: "t = 0.500 s  end  wave"."""
        e = self.events
        out = []
        for ev in e[e["instance"] == i]:
            what = self.movement.nodes[ev["node"]].path if ev["node"] >= 0 else self.movement.name
            line = f"t = {ev['time']:.3f} s  {EVENT_KINDS[ev['kind']]:6s} {what}"
            if EVENT_KINDS[ev["kind"]] in ("fail", "broken"):
                line += f"  ({self.why(i)})"
            out.append(line)
        return out

    def why(self, i: int) -> str:
        """Why instance i stopped ("" while it runs or once it is done)."""
        e = self._stops()
        e = e[e["instance"] == i]
        return f"{self._reason(e[0])} at t = {e['time'][0]:.3f} s" if len(e) else ""

    def reasons(self) -> dict[str, int]:
        """How many instances stopped for each reason."""
        out: dict[str, int] = {}
        for ev in self._stops():
            key = self._reason(ev)
            out[key] = out.get(key, 0) + 1
        return out

    def stops(self) -> dict[str, np.ndarray]:
        """Why each instance stopped, each [N]: movement (the failed movement's path; "" for a
        broken state, or while running or done), condition ("initial: <condition>",
        "intermediate: <condition>", "non-finite or runaway state"; "" if it did not stop) and
        time (s; NaN if it did not stop). Vectorised over the stop events."""
        n = self.sim.n
        out = {"movement": np.full(n, "", object), "condition": np.full(n, "", object), "time": np.full(n, np.nan)}
        e = self._stops()
        if len(e):
            e = e[np.unique(e["instance"], return_index=True)[1]]
            key = np.stack([e["kind"], e["node"], self._fail_initial[e["instance"]].astype(int)], 1)
            combos, inv = np.unique(key, axis=0, return_inverse=True)
            for c, (kind, node, initial) in enumerate(combos):
                rows = e["instance"][inv.ravel() == c]
                if EVENT_KINDS[kind] == "broken":
                    out["condition"][rows] = "non-finite or runaway state"
                    continue
                m = self.movement.nodes[node]
                role = "initial" if initial else "intermediate"
                out["movement"][rows] = m.path
                out["condition"][rows] = f"{role}: {m.movement.initial if initial else m.movement.intermediate}"
            out["time"][e["instance"]] = e["time"]
        return {k: v.astype(str) if v.dtype == object else v for k, v in out.items()}

    def _stops(self) -> np.ndarray:
        e = self.events
        return e[np.isin(e["kind"], [EVENT_KINDS.index("fail"), EVENT_KINDS.index("broken")])]

    def _reason(self, ev) -> str:
        if EVENT_KINDS[ev["kind"]] == "broken":
            return "non-finite or runaway state (frozen)"
        node = self.movement.nodes[ev["node"]]
        role = "initial" if self._fail_initial[ev["instance"]] else "intermediate"
        cond = node.movement.initial if role == "initial" else node.movement.intermediate
        return f"movement '{node.path}': {role} condition {cond} failed"

    def status_names(self) -> np.ndarray:
        return np.array(STATUS_NAMES)[self.status]
