"""Conditions of the running movements, evaluated on the device every step and latched.

A plan's conditions are postfix programs (warpanim/conditions.py compiles them):
``op[p]`` one of TRUE, SUPPORT, COORD, ELAPSED (leaves: push a bool) or AND n, OR n, NOT
(pop n or 1, push one); ``arg[p]`` the support group (4 g + 2 all + present) or the DOF
(2 k + ideal); ``leaf[p]`` the index of the leaf's numbers in ``slot_leaf``.

Per instance i and track (slot) s the state holds the running node ``slot_node[i, s]`` (-1:
none), its start step, its leaf numbers (per instance, resolved from its parameters) and the
latch: kind 0 running, 1 final condition held, 2 intermediate failed, 3 initial failed, plus
4 x the step count at which it latched (one array, one read). A latched slot is not evaluated again until the
scheduler gives it its next movement.
"""

import warp as wp

from .dynamics import Model
from .splines import spline_eval

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)

OP_TRUE = wp.constant(0)
OP_SUPPORT = wp.constant(1)
OP_COORD = wp.constant(2)
OP_ELAPSED = wp.constant(3)
OP_AND = wp.constant(4)
OP_OR = wp.constant(5)
OP_NOT = wp.constant(6)

vec16i = wp.types.vector(length=16, dtype=int)


@wp.struct
class Programs:
    """The condition programs of a movement plan, immutable while it runs."""

    op: wp.array(dtype=int)  # [P]
    arg: wp.array(dtype=int)  # [P]
    leaf: wp.array(dtype=int)  # [P]
    node_prog: wp.array2d(dtype=int)  # [nodes, 6]: (start, end) of the initial, intermediate, final programs
    group_start: wp.array(dtype=int)  # [G + 1] CSR over group_pts
    group_pts: wp.array(dtype=int)  # support point indices of each group
    lift: wp.array2d(dtype=int)  # [nodes, nsp] 1 where the node's movement lifts the support point (swing)


@wp.struct
class Slots:
    """What the movements running on each track of each instance are; the step changes the latches."""

    node: wp.array2d(dtype=int)  # [N, T] running node, -1 none
    start: wp.array2d(dtype=int)  # [N, T] the step count at which it started
    fresh: wp.array2d(dtype=int)  # [N, T] 1 until its initial condition has been checked
    leaf: wp.array3d(dtype=wp.vec2)  # [N, T, L] (centre, radius) in rad or m, or (at_least, at_most) in steps
    latch: wp.array2d(dtype=int)  # [N, T] kind + 4 x the step count at which it latched; kind 0 running,
    #                                        1 final held, 2 intermediate failed, 3 initial failed
    lift: wp.array3d(dtype=int)  # [N, T, nsp] 1 where it lifts the support point now: its node's Programs.lift
    #                              from its start, changed by a feedback movement whose swing alternates


@wp.func
def run_program(pr: Programs, sl: Slots, m: Model, i: int, s: int, first: int, last: int, nstep: int, t: float,
                q: wp.array2d(dtype=float), support: wp.array2d(dtype=int), seg_t: wp.array3d(dtype=float),
                seg_c: wp.array3d(dtype=wp.vec4), seg_n: wp.array2d(dtype=int), hold: wp.array2d(dtype=float),
                end_t: wp.array2d(dtype=float)):
    """Value (0 or 1) of program ops [first, last) for instance i, slot s, at step count nstep
    (time t, s). Elapsed time is counted in whole steps, so that "at least 0.5 s" holds from
    exactly the 500th step at dt = 1 ms on."""
    stack = vec16i()
    top = int(0)
    for p in range(first, last):
        op = pr.op[p]
        arg = pr.arg[p]
        val = int(1)
        if op == OP_SUPPORT:
            g = arg / 4
            every = (arg / 2) % 2
            any_on = int(0)
            all_on = int(1)
            for j in range(pr.group_start[g], pr.group_start[g + 1]):
                if support[i, pr.group_pts[j]] != 0:
                    any_on = 1
                else:
                    all_on = 0
            val = any_on
            if every == 1:
                val = all_on
            if arg % 2 == 0:
                val = 1 - val
        elif op == OP_COORD:
            k = arg / 2
            lv = sl.leaf[i, s, pr.leaf[p]]
            centre = lv[0]
            if arg % 2 == 1:
                centre = spline_eval(seg_t, seg_c, seg_n, hold, end_t, i, k, t)[0]
            val = int(wp.abs(q[i, m.jnt_qposadr[m.dof_jnt[k]]] - centre) <= lv[1])
        elif op == OP_ELAPSED:
            lv = sl.leaf[i, s, pr.leaf[p]]
            e = float(nstep - sl.start[i, s])
            val = int(e >= lv[0] and e <= lv[1])
        elif op == OP_NOT:
            top -= 1
            val = 1 - stack[top]
        elif op == OP_AND or op == OP_OR:
            acc = int(0)
            if op == OP_AND:
                acc = 1
            for _ in range(arg):
                top -= 1
                if op == OP_AND:
                    acc = acc * stack[top]
                else:
                    acc = wp.max(acc, stack[top])
            val = acc
        stack[top] = val
        top += 1
    return stack[0]


@wp.func
def check_conditions(pr: Programs, sl: Slots, m: Model, i: int, which: int, nstep: int, t: float,
                     q: wp.array2d(dtype=float), support: wp.array2d(dtype=int), seg_t: wp.array3d(dtype=float),
                     seg_c: wp.array3d(dtype=wp.vec4), seg_n: wp.array2d(dtype=int), hold: wp.array2d(dtype=float),
                     end_t: wp.array2d(dtype=float)):
    """which = INITIAL: check the initial conditions of the slots that just started; else the
    intermediate and final conditions of every running slot. Latches; returns 0 if a condition
    failed (the instance stops), else 1."""
    ok = int(1)
    for s in range(sl.node.shape[1]):
        node = sl.node[i, s]
        if node < 0 or sl.latch[i, s] != 0:
            continue
        if which == 0:
            if sl.fresh[i, s] == 0:
                continue
            sl.fresh[i, s] = 0
            if run_program(pr, sl, m, i, s, pr.node_prog[node, 0], pr.node_prog[node, 1], nstep, t, q, support,
                           seg_t, seg_c, seg_n, hold, end_t) == 0:
                sl.latch[i, s] = 3 + 4 * nstep
                ok = 0
        else:
            if run_program(pr, sl, m, i, s, pr.node_prog[node, 2], pr.node_prog[node, 3], nstep, t, q, support,
                           seg_t, seg_c, seg_n, hold, end_t) == 0:
                sl.latch[i, s] = 2 + 4 * nstep
                ok = 0
            elif run_program(pr, sl, m, i, s, pr.node_prog[node, 4], pr.node_prog[node, 5], nstep, t, q,
                             support, seg_t, seg_c, seg_n, hold, end_t) == 1:
                sl.latch[i, s] = 1 + 4 * nstep
    return ok


@wp.kernel
def set_slots_kernel(sl: Slots, pr: Programs, nstep: wp.array(dtype=int), ints: wp.array(dtype=int),
                     leaf: wp.array2d(dtype=wp.vec2)):
    """Give n (instance, slot) pairs their node (-1: none), started now, unlatched, lifting what
    the node lifts; ints: n instances, n slots, n nodes; leaf [n, L] the node's leaf numbers."""
    r = wp.tid()
    n = leaf.shape[0]
    i = ints[r]
    s = ints[n + r]
    node = ints[2 * n + r]
    sl.node[i, s] = node
    sl.start[i, s] = nstep[i]
    sl.fresh[i, s] = int(node >= 0)
    sl.latch[i, s] = 0
    for j in range(leaf.shape[1]):
        sl.leaf[i, s, j] = leaf[r, j]
    for p in range(sl.lift.shape[2]):
        sl.lift[i, s, p] = wp.where(node >= 0, pr.lift[wp.max(node, 0), p], 0)


@wp.kernel
def set_lift_kernel(sl: Slots, rows: wp.array(dtype=int), slot: int, lift: wp.array2d(dtype=int)):
    """The support points [n, nsp] that the movement on track ``slot`` of instances ``rows`` lifts now."""
    r, p = wp.tid()
    sl.lift[rows[r], slot, p] = lift[r, p]
