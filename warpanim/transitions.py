"""Transition synthesis: the shortest sequence of library movements that connects two movements.

Where a movement A cannot be followed by B (A's final or intermediate condition contradicts
B's initial or intermediate one, ``conditions.contradiction``), the library is searched for movements
M1 ... Mk such that A, M1, ..., Mk, B can follow each other; cost: the sum of their nominal
durations at their defaults (Dijkstra). What is known after a movement: the facts of its final
and intermediate conditions; a movement that says nothing of support (a wave) keeps the support
facts from before it. ``CompoundMovement(..., library=, character=)`` inserts the sequence
between consecutive elementary parts of a track (sit_down, walk_start gets stand_up between).
"""

from __future__ import annotations

import heapq

from .conditions import Support, contradiction, facts
from .movement import ElementaryMovement, MovementError

MAX_LENGTH = 4  # most movements in one transition


class TransitionError(MovementError):
    pass


def after(m: ElementaryMovement, before: list, e: dict) -> list:
    """The facts [(condition, env)] that hold when m ends, given those that held when it began."""
    new = [(f, e) for c in (m.final_condition, m.intermediate) for f in facts(c)]
    if not any(isinstance(f, Support) for f, _ in new):
        new += [(f, fe) for f, fe in before if isinstance(f, Support)]
    return new


def conflict(known: list, m: ElementaryMovement, e: dict, ch) -> str | None:
    """Why m cannot start where ``known`` facts hold (its initial condition, or its intermediate
    one, which holds from its start on, contradicts one), or None."""
    for f, fe in known:
        for c in (m.initial, m.intermediate):
            why = contradiction(f, c, ch, fe, e)
            if why:
                return why
    return None


def find_transition(a: ElementaryMovement, b: ElementaryMovement, library: dict, ch=None,
                    env_a: dict | None = None, env_b: dict | None = None) -> list[str]:
    """Names of the library movements to put between a and b (empty if none is needed); the
    cheapest by nominal duration. TransitionError if the library has no such sequence."""
    env_a, env_b = env_a or a.env(), env_b or b.env()
    start = after(a, [], env_a)
    if conflict(start, b, env_b, ch) is None:
        return []
    cands = {n: (m, m.env()) for n, m in library.items() if isinstance(m, ElementaryMovement)}
    cost = {n: float(e["duration"][0]) for n, (m, e) in cands.items()}
    heap, count = [(0.0, 0, [], start)], 1
    seen = set()
    while heap:
        c, _, path, known = heapq.heappop(heap)
        if path and conflict(known, b, env_b, ch) is None:
            return path
        key = (path[-1] if path else None, len(path))
        if key in seen or len(path) >= MAX_LENGTH:
            continue
        seen.add(key)
        for n, (m, e) in cands.items():
            if conflict(known, m, e, ch) is None and n not in path:
                heapq.heappush(heap, (c + cost[n], count, path + [n], after(m, known, e)))
                count += 1
    raise TransitionError(f"no sequence of at most {MAX_LENGTH} library movements leads from '{a.name}' to "
                          f"'{b.name}': {conflict(start, b, env_b, ch)}; the library has "
                          f"{', '.join(sorted(cands))}")
