"""``wa.Simulation``: N instances of one character, stepped on the device.

    sim = wa.Simulation(ch, num_instances=N, dt=1e-3, device=None)   # ground plane at z = 0
    sim.set_state(q, qd)                   # [N, nq], [N, nv]
    sim.set_keys("knee_flex_l", times, values)   # times [K] or [N, K] s from now, values [N, K]
    sim.relax(["knee_flex_l"])             # limp: muscles off until keys are set again
    sim.step(n)                            # n steps; on CUDA one captured graph per chunk, on the CPU in threads
    sim.q, sim.qd, sim.tau, sim.strain, sim.support, sim.time, sim.status

The character model and the muscle table are uploaded once; the state (q, qd, strains,
spline segments, contacts, pushes) lives on the device and nothing in a step reads back to
the host. Output frames (q at ``fps``) are recorded on the device and fetched by ``frames()``.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import warp as wp

from ._warp import resolve_device
from .character import Character
from .dynamics import _batch
from .movement import PackedKeys, split_state
from .kernels.contact import Contact
from .kernels.dynamics import make_data
from .kernels.conditions import Programs, Slots
from .kernels import outcomes as oc
from .kernels.splines import fit_keys_kernel
from .kernels.step import State, gather_state_kernel, relax_kernel, sense_kernel, step_kernel
from .muscles import make_muscles


@dataclasses.dataclass
class ContactParams:
    """Contact with the ground and static boxes, per scene.

    Defaults, for dt = 1 ms and the 70 kg humanoid: a standing body needs a rotational contact
    stiffness (sum of k x^2 over its sole points) well above m g h, or the rigid posture tips
    over on its springs like an inverted pendulum: 1e5 N/m per point gives about 5x (0.4 mm of
    penetration standing); damping is limited by the explicit step on a light foot (c dt / m < 2),
    unless implicit_damping makes its normal part implicit.
    Stiffnesses and dampings are for body scale 1: a variant of body scale s (Character.
    with_variants) gets them times s^2 and s^2.5, so that its contact is the unscaled one's on its
    own length and time scales (s, sqrt(s)): the same sinkage for its size under its own weight,
    the same damping ratio. (Unscaled, small bodies' light feet chattered on springs made for
    heavier ones: of 128 walk variants over 25 s, 22 fell, 15 of them at scales below 0.95;
    scaled, 13 and 9. Softer springs for every body helped the small and felled the large.)
    """

    stiffness: float = 1.0e5  # N/m per support point
    damping: float = 200.0  # N s/m per support point
    friction: float = 0.9  # Coulomb coefficient
    tangent_stiffness: float = 1.0e5  # N/m, stiction spring
    tangent_damping: float = 200.0  # N s/m
    # the normal damping made implicit in the step (kernels/dynamics.py, contact_damping): stable
    # at any damping on light segments (docs/motions-log.md, "The contact's damping made implicit")
    implicit_damping: bool = True
    ground: bool = True  # the plane z = ground_z
    ground_z: float = 0.0
    boxes: list = dataclasses.field(default_factory=list)  # (center xyz, half sizes xyz, quat wxyz or None)

    def validate(self):
        for k in ("stiffness", "damping", "friction", "tangent_stiffness", "tangent_damping"):
            if not (np.isfinite(getattr(self, k)) and getattr(self, k) >= 0):
                raise ValueError(f"contact {k} must be finite and >= 0, got {getattr(self, k)}")
        if self.tangent_stiffness <= 0:
            raise ValueError("contact tangent_stiffness must be > 0")
        for j, box in enumerate(self.boxes):
            if len(box) not in (2, 3) or np.any(np.asarray(box[1], float) <= 0):
                raise ValueError(f"contact box {j} must be (center, half sizes > 0[, quat wxyz])")


MIN_SHARE = 16  # instances: the fewest a CPU thread steps (Simulation's threads)
_POOL = {"threads": 0, "pool": None}  # the CPU threads that step simulations, shared; made when first asked for


def cpu_count() -> int:
    """The CPUs this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _pool(threads: int) -> ThreadPoolExecutor:
    """The shared pool, made anew where it has fewer than ``threads`` threads."""
    if _POOL["threads"] < threads:
        if _POOL["pool"] is not None:
            _POOL["pool"].shutdown(wait=False)
        _POOL.update(threads=threads, pool=ThreadPoolExecutor(threads, thread_name_prefix="warpanim-step"))
    return _POOL["pool"]


def default_block_dim(n: int, device) -> int:
    """CUDA threads per block for a one-thread-per-instance kernel over n instances: the largest of
    256, 128, 64, 32 that gives at least one block per SM, else 32. Few instances in large blocks
    leave most SMs idle (at 8192 instances, 256 per block fill 32 of an H100's 132 SMs); the
    measurements are in benchmarks/RESULTS.md (step, threads per block)."""
    sms = max(1, getattr(wp.get_device(device), "sm_count", 0) or 1)
    for b in (256, 128, 64):
        if -(-n // b) >= sms:
            return b
    return 32


class Simulation:
    """N instances of one character on one device (see module docstring); instance i starts in
    the rest pose of variant i % V, at rest.

    preview: the re-interpolation horizon H (s). fps: output frames per second (None: none).
    max_keys: the most keys a DOF's ideal trajectory holds at once. max_pushes: the most
    pushes an instance holds. block_dim: CUDA threads per block of the step (one thread per
    instance); by default the largest of 256, 128, 64, 32 that still gives every SM of the card
    a block (see ``default_block_dim``). outcomes: accumulate what ``outcomes()`` reads at
    every step (as sweeps do; off by default, it costs the step 2 to 5 %). threads: on the CPU,
    the threads that step the instances, each a share (at least MIN_SHARE instances); by default
    as many as this process has CPUs. The results are the same to the last bit for any number.
    """

    def __init__(self, ch: Character, num_instances: int, dt: float = 1e-3, device=None, *,
                 preview: float = 0.08, fps: float | None = None, contact: ContactParams | None = None,
                 max_keys: int = 16, max_pushes: int = 8, block_dim: int | None = None, outcomes: bool = False,
                 threads: int | None = None):
        if not isinstance(ch, Character):
            raise TypeError(f"expected a Character (warpanim.load_character), got {type(ch).__name__}")
        if int(num_instances) < 1:
            raise ValueError(f"num_instances must be >= 1, got {num_instances}")
        if not dt > 0 or not preview > dt:
            raise ValueError(f"need dt > 0 and preview > dt, got dt={dt}, preview={preview}")
        self.ch, self.n, self.dt, self.preview = ch, int(num_instances), float(dt), float(preview)
        self.device = resolve_device(device)
        self.max_keys, self.max_pushes = int(max_keys), int(max_pushes)
        self.block_dim = default_block_dim(self.n, self.device) if block_dim is None else int(block_dim)
        if threads is not None and int(threads) < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        self.threads = 1 if wp.get_device(self.device).is_cuda else max(1, min(
            int(threads) if threads is not None else cpu_count(), self.n // MIN_SHARE))
        if fps is not None and not 0 < fps <= 1.0 / dt:
            raise ValueError(f"fps must be in (0, 1/dt = {1.0 / dt:g}], got {fps}")
        self.fps = None if fps is None else float(fps)
        self._frames, self._frame_steps = [], []
        self._graphs = {}
        self.steps = 0
        dev, n, nv = self.device, self.n, ch.nv
        self._m = ch.device_model(dev)
        self._mu = make_muscles(ch, dev)
        self._d = make_data(self._m, n, dev)
        self._c = self._contact((contact or ContactParams()))
        z = lambda shape, dt=float: wp.zeros(shape, dtype=dt, device=dev)  # noqa: E731
        st = State()
        st.q, st.qd, st.qdd, st.qdd_cmd = z((n, ch.nq)), z((n, nv)), z((n, nv)), z((n, nv))
        st.need, st.tau, st.damp, st.strain = z((n, nv)), z((n, nv)), z((n, nv)), z((n, nv, 2))
        st.nstep, st.t, st.status = z(n, int), z(n), z(n, int)
        nsp = max(len(ch.support_point_names), 1)
        st.support, st.anchor = z((n, nsp), int), z((n, nsp), wp.vec3)
        st.xfrc, st.xfrc_id, st.fsp = z((n, ch.nbody, 6)), z((n, ch.nbody, 6)), z((n, nsp, 6))
        st.cdamp = z((n, nsp, 7))
        st.seg_t, st.seg_c = z((n, nv, self.max_keys)), z((n, nv, self.max_keys), wp.vec4)
        st.seg_n, st.hold, st.end_t = z((n, nv), int), z((n, nv)), z((n, nv))
        P = self.max_pushes
        st.push_body = wp.full((n, P), -1, dtype=int, device=dev)
        st.push_force, st.push_start, st.push_end = z((n, P), wp.vec3), z((n, P)), z((n, P))
        st.outcomes = z((n if outcomes else 0, oc.NOUT))
        self._npush = np.zeros(n, np.int64)
        self._st = st
        self._frame_buf = z((1, 1, 1))
        self.attach_movements(*empty_plan(n, dev))
        self.set_state(ch.rest_pose()[np.arange(n) % ch.num_variants], np.zeros((n, nv)))

    def _contact(self, p: ContactParams) -> Contact:
        p.validate()
        c = Contact()
        for k in ("stiffness", "damping", "tangent_stiffness", "tangent_damping", "friction", "ground_z"):
            setattr(c, k, float(getattr(p, k)))
        c.ground, c.nbox, c.implicit = int(p.ground), len(p.boxes), int(bool(p.implicit_damping))
        boxes = p.boxes or [((0, 0, 0), (1, 1, 1), None)]
        quat = [np.asarray(b[2] if len(b) > 2 and b[2] is not None else (1, 0, 0, 0), float) for b in boxes]
        c.box_pos = wp.array(np.array([b[0] for b in boxes], np.float32), dtype=wp.vec3, device=self.device)
        c.box_half = wp.array(np.array([b[1] for b in boxes], np.float32), dtype=wp.vec3, device=self.device)
        c.box_rot = wp.array(np.array([(q / np.linalg.norm(q))[[1, 2, 3, 0]] for q in quat], np.float32),
                             dtype=wp.quat, device=self.device)
        return c

    # ----------------------------------------------------------------------- state in and out

    def set_state(self, q, qd):
        """Set q [N, nq] and qd [N, nv]; every DOF's ideal becomes "hold this pose"; strains,
        contacts and failure flags are cleared, time is kept."""
        q = _batch("q", q, self.ch.nq, self.n)
        qd = _batch("qd", qd, self.ch.nv, self.n)
        st = self._st
        st.q.assign(q)
        st.qd.assign(qd)
        for a in (st.qdd, st.qdd_cmd, st.strain, st.support, st.status, st.seg_n, st.end_t):
            a.zero_()
        st.hold.assign(self._dof_positions(q))
        wp.launch(sense_kernel, dim=self.n, device=self.device, inputs=[self._m, self._c, st, self._d])

    def attach_movements(self, programs: Programs, slots: Slots):
        """The condition programs and per-track slots the step evaluates (the scheduler's)."""
        self._pr, self._sl = programs, slots
        self._graphs.clear()

    def _dof_positions(self, q: np.ndarray) -> np.ndarray:
        """Position of every velocity DOF [N, nv] (0 for a free joint's DOFs)."""
        ch = self.ch
        out = np.zeros((len(q), ch.nv), np.float32)
        for j, t in enumerate(ch.jnt_type):
            if t != 0:
                out[:, ch.jnt_dofadr[j]] = q[:, ch.jnt_qposadr[j]]
        return out

    def set_keys(self, dof, times, values, instances=None):
        """The ideal trajectory of one DOF (name or index), from its current state through keys.

        times [K] or [n, K]: s from now, increasing, > 0; values [n, K] (rad or m), n the number
        of instances given (default: all N). The C2 cubic spline starts at the DOF's current
        position and velocity and ends at rest on the last key, which it holds after that.
        """
        rows = np.arange(self.n) if instances is None else np.asarray(instances, np.int64).reshape(-1)
        if len(rows) and (rows.min() < 0 or rows.max() >= self.n):
            raise ValueError(f"instances must lie in 0..{self.n - 1}")
        self.upload_keys(rows, {dof: (times, values)})

    def rows_state(self, rows: np.ndarray, on_device: bool = False):
        """q [n, nq], qd [n, nv], support [n, nsp] (bool) and time [n] (s) of some instances,
        read from the device in one copy; ``on_device``: the Warp array [n, nq + nv + nsp + 1]
        (float32; q, qd, support as 0 / 1, time) they are read from, on this simulation's device."""
        ch, n = self.ch, len(rows)
        nsp = self._st.support.shape[1]
        out = wp.empty((n, ch.nq + ch.nv + nsp + 1), dtype=float, device=self.device)
        if n:
            wp.launch(gather_state_kernel, dim=n, device=self.device, inputs=[self._st, self._ints(rows), out])
        return out if on_device else split_state(ch, out.numpy())

    def upload_keys(self, rows: np.ndarray, keys, owner: str = ""):
        """Ideal trajectories {dof: (times, values)} (see set_keys), or PackedKeys, for instances
        ``rows``, fitted on the device from their state now (kernels/splines.py: fit_keys_kernel):
        one upload, one launch."""
        ch, n, S = self.ch, len(rows), self.max_keys
        if n == 0 or not keys:
            return
        who = f"{owner}: " if owner else ""
        if isinstance(keys, PackedKeys):
            packed, W = keys.keys, keys.keys.shape[2] // 2
            if packed.shape[:2] != (n, len(keys.dofs)) or not 1 <= W <= S:
                raise ValueError(f"{who}packed keys must have shape [{n}, {len(keys.dofs)}, 2 W], W from 1 to "
                                 f"max_keys={S}, got {list(packed.shape)}")
            if packed.device != wp.get_device(self.device):
                packed = wp.clone(packed, device=self.device)
            self._fit(rows, [self._actuated(d, who) for d in keys.dofs], np.full(len(keys.dofs), W), packed)
            return
        dofs, checked = [], []
        for dof, (times, values) in keys.items():
            k = self._actuated(dof, who)
            name = ch.dof_names[k]
            values, times = np.asarray(values, float), np.asarray(times, float)
            if values.ndim == 1:
                values = np.broadcast_to(values, (n, len(values)))
            if values.ndim != 2 or values.shape[0] != n:
                raise ValueError(f"{who}'{name}': values must have shape [{n}, K], got {list(values.shape)}")
            K = values.shape[1]
            times = np.broadcast_to(times, (n, K)) if times.ndim == 1 else times
            if times.shape != (n, K):
                raise ValueError(f"{who}'{name}': times must have shape [{K}] or [{n}, {K}], "
                                 f"got {list(np.shape(times))}")
            if K < 1 or K > S:
                raise ValueError(f"{who}'{name}': between 1 and max_keys={S} keys per DOF, got {K}")
            dofs.append(k)
            checked.append((times, values))
        W = max(t.shape[1] for t, _ in checked)
        packed = np.zeros((n, len(dofs), 2 * W), np.float32)  # per row and DOF: times [W], values [W]
        for c, (times, values) in enumerate(checked):
            packed[:, c, :times.shape[1]] = times
            packed[:, c, W:W + times.shape[1]] = values
        # checked as packed, all DOFs at once (a feedback movement uploads every tick): finite and
        # increasing in float32, as the fit reads them
        counts = np.array([t.shape[1] for t, _ in checked])
        finite = np.isfinite(packed).all((0, 2))
        t = packed[:, :, :W]
        later = np.arange(1, W)[None] < counts[:, None]  # [dofs, W - 1]: a key after the first
        ordered = ~((t[:, :, 0] <= 0).any(0) | ((np.diff(t, axis=2) <= 0) & later).any((0, 2)))
        for c in np.nonzero(~(finite & ordered))[0]:
            name = ch.dof_names[dofs[c]]
            if not finite[c]:
                raise ValueError(f"{who}'{name}': key times and values must be finite (in float32)")
            raise ValueError(f"{who}'{name}': key times must be > 0 (s from now) and strictly increasing")
        self._fit(rows, dofs, counts, wp.array(packed, dtype=float, device=self.device))

    def _actuated(self, dof, who) -> int:
        """The index of a DOF that muscles drive; a clear error for the free root's."""
        k = self.ch.dof_index(dof)
        if self.ch.jnt_type[self.ch.dof_jnt[k]] == 0:
            raise ValueError(f"{who}DOF '{self.ch.dof_names[k]}' belongs to the free root, which is unactuated")
        return k

    def _fit(self, rows, dofs, counts, packed: wp.array):
        """The spline fit of keys packed [n, D, 2 W] (on this device) for DOFs dofs [D] with counts [D]."""
        st, a, dofs = self._st, self._ints, np.asarray(dofs)
        wp.launch(fit_keys_kernel, dim=(len(rows), len(dofs)), device=self.device,
                  inputs=[st.q, st.qd, st.t, a(rows), a(dofs), a(self.ch.jnt_qposadr[self.ch.dof_jnt[dofs]]), a(counts),
                          packed],
                  outputs=[st.seg_t, st.seg_c, st.seg_n, st.hold, st.end_t])

    def _ints(self, x) -> wp.array:
        return wp.array(np.asarray(x, np.int32), dtype=int, device=self.device)

    def relax(self, dofs, instances=None):
        """Switch the muscles of these DOFs (names or indices) off on the given instances (default
        all N): the DOFs go limp, their strains decay at the fall rate and only the passive
        elastic forces near the joint limits act, until keys are set for them again (set_keys,
        or a movement that drives them)."""
        rows = np.arange(self.n) if instances is None else np.asarray(instances, np.int64).reshape(-1)
        ks = [self.ch.dof_index(d) for d in dofs]
        if any(self.ch.jnt_type[self.ch.dof_jnt[k]] == 0 for k in ks):
            raise ValueError("the free root's DOFs have no muscles to relax")
        if not len(rows) or not ks:
            return
        a = self._ints
        wp.launch(relax_kernel, dim=(len(rows), len(ks)), device=self.device,
                  inputs=[self._st, a(rows), a(ks), a(self.ch.jnt_qposadr[self.ch.dof_jnt[ks]])])

    def push(self, body: str | int, force, start, duration, instances=None):
        """Push a body (name or index) with force [3] or [n, 3] (N, world, at its CoM) from
        ``start`` (s of simulated time; a number or [n]) for ``duration`` s (a number or [n]),
        on the given instances (default all N). Pushes add up: each instance holds up to
        ``max_pushes``, past or future."""
        b = self.ch.body_names.index(body) if isinstance(body, str) else int(body)
        if not 0 <= b < self.ch.nbody:
            raise ValueError(f"body {body!r} out of range 0..{self.ch.nbody - 1}")
        rows = np.arange(self.n) if instances is None else np.asarray(instances, np.int64).reshape(-1)
        force = np.broadcast_to(np.asarray(force, np.float32), (len(rows), 3))
        start = np.broadcast_to(np.asarray(start, float), len(rows))
        duration = np.broadcast_to(np.asarray(duration, float), len(rows))
        if not (np.isfinite(force).all() and np.isfinite(start).all() and np.all(duration > 0)):
            raise ValueError("push force and start must be finite and duration > 0")
        slot = self._npush[rows]
        if np.any(slot >= self.max_pushes):
            raise ValueError(f"an instance holds at most max_pushes={self.max_pushes} pushes")
        st = self._st
        for name, values in (("push_body", b), ("push_force", force), ("push_start", start),
                             ("push_end", start + duration)):
            a = getattr(st, name).numpy()
            a[rows, slot] = values
            getattr(st, name).assign(a)
        self._npush[rows] += 1

    # ---------------------------------------------------------------------------- stepping

    def step(self, n: int = 1):
        """Advance every instance by n steps (one captured CUDA graph per chunk on CUDA)."""
        n = int(n)
        if n < 1:
            return
        if self.fps and self.steps == 0 and not self._frames:  # frame 0: the state before the first step
            self._frames.append(wp.clone(self._st.q).reshape((1, self.n, self.ch.nq)))
            self._frame_steps.append(0)
        slots = []  # (frame index, step within this chunk) of the frames this chunk ends on
        if self.fps:
            for s in range(self.steps + 1, self.steps + n + 1):
                k = int(round(s * self.fps * self.dt))
                if int(round(k / (self.fps * self.dt))) == s:
                    slots.append((k, s - self.steps - 1))
        nframes = len(slots)
        key = (n, tuple(local for _, local in slots))
        if nframes and (self._frame_buf.shape[0] < nframes or self._frame_buf.shape[1:] != (self.n, self.ch.nq)):
            self._frame_buf = wp.zeros((nframes, self.n, self.ch.nq), dtype=float, device=self.device)
            self._graphs.clear()
        slot_of = {local: f for f, (_, local) in enumerate(slots)}

        def launch(slot, first=0, count=self.n, record=False):
            return wp.launch(step_kernel, dim=count, device=self.device, record_cmd=record, block_dim=self.block_dim,
                             inputs=[
                                 self._m, self._mu, self._c, self._st, self._d, self._pr, self._sl, self.dt,
                                 self.preview, self._frame_buf, slot, first])

        if wp.get_device(self.device).is_cuda:
            if key not in self._graphs:
                with wp.ScopedCapture(device=self.device) as cap:
                    for k in range(n):
                        launch(slot_of.get(k, -1))
                self._graphs[key] = cap.graph
            wp.capture_launch(self._graphs[key])
        else:  # recorded launches, one per thread's share of the instances: the arguments are packed once
            if "cpu" not in self._graphs:
                edges = np.linspace(0, self.n, self.threads + 1).round().astype(int)
                self._graphs["cpu"] = [launch(-1, a, b - a, record=True) for a, b in zip(edges[:-1], edges[1:])]

            def run(cmd):
                for k in range(n):
                    cmd.set_param_at_index(10, slot_of.get(k, -1))
                    cmd.launch()
            cmds = self._graphs["cpu"]
            if len(cmds) == 1:
                run(cmds[0])
            else:  # Warp's CPU launches release the GIL; instances do not touch each other in a step
                list(_pool(len(cmds)).map(run, cmds))
        if nframes:
            self._frames.append(wp.clone(self._frame_buf[:nframes]))
            self._frame_steps += [k for k, _ in slots]
        self.steps += n

    def frames(self, start: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Recorded output frames from frame ``start`` on: times [F] (s, k / fps) and q [F, N, nq].
        Frame k holds the state at the step nearest to k / fps (within dt / 2); frame 0 the
        state before the first step. Only the chunks holding those frames are copied."""
        parts, first = [], 0
        for chunk in self._frames:
            if first + chunk.shape[0] > start:
                parts.append(chunk.numpy()[max(start - first, 0):])
            first += chunk.shape[0]
        if not parts:
            return np.zeros(0), np.zeros((0, self.n, self.ch.nq), np.float32)
        return np.array(self._frame_steps[start:]) / self.fps, np.concatenate(parts)

    # ---------------------------------------------------------------------------- read-outs
    # Copies: on the CPU, warp's numpy() shares the state's memory, which the next step changes.

    q = property(lambda self: _copy(self._st.q), doc="[N, nq] generalized positions")
    qd = property(lambda self: _copy(self._st.qd), doc="[N, nv] generalized velocities")
    qdd = property(lambda self: _copy(self._st.qdd), doc="[N, nv] accelerations of the last step")
    tau = property(lambda self: _copy(self._st.tau), doc="[N, nv] forces the muscles applied in the last step")
    need = property(lambda self: _copy(self._st.need), doc="[N, nv] forces inverse dynamics asked for")
    strain = property(lambda self: _copy(self._st.strain), doc="[N, nv, 2] muscle strains in [0, 1]")
    support = property(lambda self: self._st.support.numpy()[:, :len(self.ch.support_point_names)].astype(bool),
                       doc="[N, n_support_points] which support points touch")
    contact = property(lambda self: _copy(self._st.fsp)[:, :len(self.ch.support_point_names)],
                       doc="[N, n_support_points, 6] each support point's contact force (N) and its torque "
                           "about the body's CoM (N m), world frame, in the current state")
    status = property(lambda self: _copy(self._st.status),
                      doc="[N] 0 running, 1 failed (non-finite or runaway; frozen), 2 stopped by a condition")

    def device_bytes(self) -> int:
        """Bytes of device memory this simulation's arrays hold (model, state, scratch, the
        attached movement programs and slots, the frame buffer)."""
        structs = (self._m, self._mu, self._c, self._st, self._d, self._pr, self._sl)
        arrays = [getattr(s, k) for s in structs for k in s._cls.vars] + [self._frame_buf]
        return sum(a.capacity for a in arrays if isinstance(a, wp.array))

    def outcomes(self) -> dict[str, np.ndarray]:
        """What each instance did since the last ``set_state`` (accumulated by every step on the
        device), each [N]: com_height_min / _mean / _max / _final (m), distance (horizontal
        displacement of the centre of mass, m), path_length (its horizontal path, m),
        muscle_peak (highest strain of any muscle, in [0, 1]: no muscle pulled more than
        StrainF VFC), strain_rate_peak (fastest change of any strain in one step, as a share of
        its rise or fall rate: at most 1 when StrainSpd held), muscle_mean (time mean of the
        mean active strain over the actuated DOFs), work (muscle work, sum of |tau qd| dt, J).
        A failed instance's values stop where it was frozen."""
        if self._st.outcomes.shape[0] == 0:
            raise ValueError("this simulation does not track outcomes: create it with outcomes=True")
        o = self._st.outcomes.numpy().astype(float)
        samples = np.maximum(o[:, oc.SAMPLES], 1)
        com = o[:, oc.COM_X:oc.COM_X + 3]
        return {"com_height_min": o[:, oc.COM_Z_MIN], "com_height_mean": np.where(
                    o[:, oc.SAMPLES] > 0, o[:, oc.COM_Z_SUM] / samples, com[:, 2]),
                "com_height_max": o[:, oc.COM_Z_MAX], "com_height_final": com[:, 2],
                "distance": np.hypot(*(com[:, :2] - o[:, oc.START_X:oc.START_X + 2]).T),
                "path_length": o[:, oc.PATH], "muscle_peak": o[:, oc.USE_PEAK],
                "strain_rate_peak": o[:, oc.RATE_PEAK],
                "muscle_mean": o[:, oc.USE_SUM] / samples, "work": o[:, oc.WORK]}

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.steps * self.dt


def _copy(a: wp.array) -> np.ndarray:
    """A host copy of a device array (numpy() of a CPU array is a view of it)."""
    h = a.numpy()
    return h.copy() if a.device.is_cpu else h


def empty_plan(n: int, device) -> tuple[Programs, Slots]:
    """Programs and slots of no movements: one track, empty."""
    z = lambda shape, dt=int: wp.zeros(shape, dtype=dt, device=device)  # noqa: E731
    pr = Programs()
    pr.op, pr.arg, pr.leaf = z(1), z(1), z(1)
    pr.node_prog, pr.group_start, pr.group_pts, pr.lift = z((1, 6)), z(2), z(1), z((1, 1))
    sl = Slots()
    sl.node = wp.full((n, 1), -1, dtype=int, device=device)
    sl.start, sl.fresh, sl.latch = z((n, 1)), z((n, 1)), z((n, 1))
    sl.leaf, sl.lift = z((n, 1, 1), wp.vec2), z((n, 1, 1))
    return pr, sl

