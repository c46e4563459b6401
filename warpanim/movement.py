"""``ElementaryMovement``: the paper's BasicMovement(t, state, {Param}) -> {StatePair}.

An elementary movement owns some DOFs, has typed parameters, initial / intermediate / final
conditions, a nominal duration, and emits keys for its DOFs, vectorised over the instances
that start it:

    class Nod(wa.ElementaryMovement):
        name = "nod"
        dofs = ("neck_flex",)
        params = (wa.Param("depth", "float", (0.0, 0.6), 0.3, "rad", "how far the head drops"),
                  wa.Param("time", "float", (0.2, 3.0), 0.8, "s", "down and up again"))
        final = wa.Elapsed(at_least=1.0, relative=True)          # the default

        def duration(self, params):
            return params["time"]

        def keys(self, t, state, params):
            T = params["time"]
            return {"neck_flex": (np.stack([T / 2, T], 1), np.stack([params["depth"], 0 * T], 1))}

``keys(t, state, params)``: t [n] s since the movement started (0 at the start; later with
``feedback = True``, when it is run again at every scheduler tick), state a
``MovementState`` of those n instances, params {name: [n] values}. It returns
{dof: (times, values)}: times [K] or [n, K] in s from now (> 0, increasing), values [n, K]
or [K] in rad or m, for DOFs among ``dofs``. Past its last key a DOF holds that value, at rest;
a value past the joint's range asks for the range's end. The step aims at the ideal trajectory
``Simulation.preview`` (0.08 s) ahead, so a feedback movement whose keys end sooner tells each
DOF to stop at its last key at every tick; to keep a DOF moving, key it past the preview (as
benchmarks/walk_plan.py does: the poses 20 to 160 ms ahead).
``limp`` names DOFs (among ``dofs``) whose muscles the movement switches off when it starts:
they go limp (only the passive elastic forces near the joint limits act) until a later
movement keys them.
``swing`` names support groups (the character's groups file: "left_foot") that the movement
lifts off the ground, as a step lifts its swing foot. While it runs and until its final
condition holds, the inverse dynamics leaves the contact on them out (kernels/step.py, step 3):
a swing foot that scuffs the ground is deflected by it, where the muscles would otherwise
drive it through the ground with up to their full strength and lift the body. The contact
still acts on the motion. Movements without ``swing`` (the default) expect every contact.
A movement whose swing changes while it runs (a walk: left foot, then right) says at its
start and at every feedback tick which of its swing groups it lifts now: ``lifted(t, state,
params)`` returns [n, len(swing)] bool (None, the default: all of them). The scheduler asks it
right after ``keys``, with the same state, so it may read what ``keys`` kept.
A feedback movement that computes its keys in a Warp kernel (the library's walk) may return
them as ``PackedKeys`` on ``state.device`` (the simulation's), in the layout the spline fit
reads: the upload then takes them where they are, without a round trip through the host.

Movements written as TOML files are loaded by ``warpanim.load_movement`` (movement_file.py).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import warp as wp

from ._warp import resolve_device
from .conditions import Condition, Elapsed
from .params import Param

DEFAULT_FINAL = Elapsed(at_least=1.0, relative=True)


class MovementError(ValueError):
    pass


_CHARACTER = ("character",)  # the memo's key for MovementState.character: keep() takes str names, never a tuple


class PackedKeys(Mapping):
    """Keys of D DOFs for n instances, already in a Warp array: ``keys`` [n, D, 2 W] (float32),
    per instance and DOF the W key times (s from now, > 0 and increasing), then the W values (rad
    or m), as Simulation.upload_keys packs {dof: (times, values)}; ``dofs`` [D] their names.
    The upload does not check them on the host: times out of order make a wrong spline, and a
    value that is not finite breaks only its instance (the step marks it failed). As a mapping
    it reads {dof: (times [n, W], values [n, W])} from the device, once, for inspection."""

    def __init__(self, dofs, keys):
        self.dofs, self.keys, self._host = tuple(dofs), keys, None

    def __getitem__(self, dof):
        if dof not in self.dofs:
            raise KeyError(dof)
        if self._host is None:
            self._host = self.keys.numpy()
        c, W = self.dofs.index(dof), self._host.shape[2] // 2
        return self._host[:, c, :W], self._host[:, c, W:]

    def __iter__(self):
        return iter(self.dofs)

    def __len__(self):
        return len(self.dofs)


def split_state(ch, a):
    """q [n, nq], qd [n, nv], support [n, nsp] (bool) and time [n] (s), float64, from a [n,
    nq + nv + nsp' + 1] as Simulation.rows_state gathers them (nsp' >= nsp support columns)."""
    a, nq, nv = np.asarray(a, float), ch.nq, ch.nv
    return a[:, :nq], a[:, nq:nq + nv], a[:, nq + nv:nq + nv + len(ch.support_point_names)] > 0.5, a[:, -1]


class MovementState:
    """The state of the n instances a movement is computed for: q [n, nq], qd [n, nv],
    support [n, nsp] (bool), time [n] (s), rows [n] (their instance numbers, so that
    ``character`` is each one's own variant); ``p(dof)`` and ``v(dof)`` read one DOF [n].
    A feedback movement keeps per-instance values from one tick to the next with ``keep(name,
    values)`` and reads them back with ``kept(name)`` (held per movement and Scheduler).
    ``device``: the simulation's (None: Warp's default), where a movement's kernels run; a
    feedback kernel reads the state there (``on_device()``) and keeps its values there
    (``on_device(name, ...)``), so that a tick needs no round trip through the host.
    ``size``: how many instances there are (rows lie below it; default: max(rows) + 1).
    ``MovementState.of_simulation`` reads q, qd, support and time from the device only when
    they are asked for."""

    def __init__(self, ch, q, qd, support, time, rows=None, memo=None, device=None, size=None):
        self.ch, self._host, self._device = ch, (q, qd, support, time), None
        self.rows = np.arange(len(q)) if rows is None else np.asarray(rows)
        self.memo = {} if memo is None else memo
        self.device = device
        self.size = int(self.rows.max()) + 1 if size is None and len(self.rows) else int(size or 0)

    @classmethod
    def of_simulation(cls, sim, rows, memo=None):
        """The state of instances ``rows`` of Simulation sim, gathered on its device in one launch."""
        state = cls(sim.ch, None, None, None, None, rows, memo, sim.device, sim.n)
        state._device, state._host = sim.rows_state(state.rows, on_device=True), None
        return state

    def _read(self):
        if self._host is None:
            self._host = split_state(self.ch, self._device.numpy())
        return self._host

    q = property(lambda self: self._read()[0])
    qd = property(lambda self: self._read()[1])
    support = property(lambda self: self._read()[2])
    time = property(lambda self: self._read()[3])

    def on_device(self, name=None, shape=(), dtype=float):
        """With no name: the state [n, nq + nv + nsp + 1] (float32; q's columns, qd's, each
        support point's 1 where it touches, else 0, and the time), as Simulation.rows_state
        gathers it, as a Warp array on ``device``. With a name: the values [size, *shape] of
        ``dtype`` kept under it for every instance, as a Warp array on ``device`` that a feedback
        kernel reads and writes at its instances' rows (made with zeros; grown, keeping its rows,
        when more instances come); ``keep`` and ``kept`` read and write it too."""
        dev = resolve_device(self.device)
        if name is None:
            if self._device is None:
                n = len(self.rows)
                support = np.zeros((n, len(self.ch.support_point_names))) if self.support is None else self.support
                time = np.zeros(n) if self.time is None else np.broadcast_to(self.time, n)
                self._device = wp.array(np.concatenate([self.q, self.qd, support, np.reshape(time, (n, 1))], 1)
                                        .astype(np.float32), dtype=float, device=dev)
            return self._device
        store, shape, dtype = self.memo.get(name), tuple(shape), {float: wp.float32, int: wp.int32}.get(dtype, dtype)
        if not isinstance(store, wp.array) or store.shape[1:] != shape or store.dtype != dtype:
            store = None
        if store is None or store.shape[0] < self.size or str(store.device) != dev:
            grown = wp.zeros((max(self.size, 1),) + shape, dtype=dtype, device=dev)
            if store is not None:
                old = store.numpy()
                host = grown.numpy()
                host[:min(len(old), len(host))] = old[:len(host)]
                grown.assign(host)
            store = self.memo[name] = grown
        return store

    def keep(self, name: str, values) -> None:
        """Keep values [n, ...] of these instances under ``name`` for later ticks."""
        store = self.memo.get(name)
        if isinstance(store, wp.array):
            host = store.numpy()
            host[self.rows] = values
            store.assign(host)
            return
        values = np.asarray(values)
        size = int(self.rows.max()) + 1 if len(self.rows) else 0
        if store is None or len(store) < size or store.shape[1:] != values.shape[1:]:
            grown = np.zeros((max(size, 0 if store is None else len(store)),) + values.shape[1:], values.dtype)
            if store is not None and store.shape[1:] == values.shape[1:]:
                grown[:len(store)] = store
            store = self.memo[name] = grown
        store[self.rows] = values

    def kept(self, name: str) -> np.ndarray:
        """The values [n, ...] kept under ``name`` for these instances (read from the device if kept there)."""
        store = self.memo[name]
        return (store.numpy() if isinstance(store, wp.array) else store)[self.rows]

    @property
    def character(self):
        """The character with one variant per row, in row order (for IK and kinematics); kept
        from tick to tick while the rows stay the same, with the model it uploads."""
        if self.ch.num_variants == 1:
            return self.ch
        rows, kept = self.rows.tobytes(), self.memo.get(_CHARACTER)
        if kept is None or kept[0] != rows:
            kept = self.memo[_CHARACTER] = (rows, self.ch.variant(self.rows))
        return kept[1]

    def p(self, dof) -> np.ndarray:
        return self.q[:, self.ch.qpos_column(dof)].astype(float)

    def v(self, dof) -> np.ndarray:
        return self.qd[:, self.ch.dof_index(dof)].astype(float)

    def touching(self, group: str) -> np.ndarray:
        """[n] whether any support point of the group touches."""
        return self.support[:, self.ch.support_group(group)].any(1)


class ElementaryMovement:
    """Base class of elementary movements; see the module docstring. Subclasses set the class
    attributes and implement ``keys`` (and ``duration`` unless it is 1 s)."""

    name: str = ""
    doc: str = ""
    dofs: tuple = ()
    params: tuple = ()
    initial: Condition | None = None
    intermediate: Condition | None = None
    final: Condition | None = None
    feedback: bool = False
    limp: tuple = ()
    swing: tuple = ()

    @property
    def param_dict(self) -> dict[str, Param]:
        return {p.name: p for p in self.params}

    @property
    def final_condition(self) -> Condition:
        return self.final if self.final is not None else DEFAULT_FINAL

    def duration(self, params: dict) -> np.ndarray:
        """Nominal duration [n] (s) for the given parameters."""
        return np.full(len(next(iter(params.values()))) if params else 1, 1.0)

    def env(self, values: dict | None = None) -> dict:
        """Parameter values for expressions: the defaults, updated with ``values``, and the
        nominal ``duration`` for them (arrays of one instance)."""
        vals = {p.name: np.asarray(p.default) for p in self.params}
        vals.update({k: np.asarray(v) for k, v in (values or {}).items()})
        vals["duration"] = self.duration({k: np.atleast_1d(v) for k, v in vals.items()} if vals else {})
        return vals

    def keys(self, t: np.ndarray, state: MovementState, params: dict) -> dict:
        raise NotImplementedError(f"movement '{self.name}' does not define keys()")

    def lifted(self, t: np.ndarray, state: MovementState, params: dict):
        """Which swing groups [n, len(swing)] (bool) the movement lifts now; None: all of them."""
        return None

    def check(self, ch):
        """Errors in the declaration against character ch (DOFs, parameter names)."""
        if not self.name:
            raise MovementError(f"{type(self).__name__}: a movement needs a name")
        for d in self.dofs:
            try:
                k = ch.dof_index(d)
            except (KeyError, IndexError) as e:
                raise MovementError(f"movement '{self.name}': {e.args[0]}") from None
            if ch.jnt_type[ch.dof_jnt[k]] == 0:
                raise MovementError(f"movement '{self.name}': '{d}' belongs to the free root, which no "
                                    "muscle drives")
        stray = [d for d in self.limp if d not in self.dofs]
        if stray:
            raise MovementError(f"movement '{self.name}': limp DOF '{stray[0]}' is not among its dofs")
        for g in self.swing:
            try:
                ch.support_group(g)
            except KeyError as e:
                raise MovementError(f"movement '{self.name}': swing: {e.args[0]}") from None
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise MovementError(f"movement '{self.name}': parameter names repeat: {names}")

    def __repr__(self):
        return f"<{type(self).__name__} '{self.name}' dofs={list(self.dofs)}>"
