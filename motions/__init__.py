"""warpanim's motion library (installed as ``warpanim.motions``): the paper's data bank.

Each ``*.toml`` file here is a movement (warpanim/movement_file.py); compounds may name the
others. Movements that need code (feedback from the state at every tick) are Python classes:
``stand`` (stand.py), ``jump`` (jump.py), ``squat``, ``bow`` and ``weight_shift`` (posture.py),
``step_left`` and ``step_right`` (side_step.py), ``turn`` (turn.py), ``sit_down`` and
``stand_up`` (seat.py) and ``walk`` (walk.py, on the gait plan of gait.py). ``library()`` loads
them all: {name: movement}. ``warpanim motions list | show NAME``.
"""

from __future__ import annotations

import functools
import pathlib


@functools.lru_cache(maxsize=1)
def _load() -> dict:
    """Elementary movements first, then the compounds (which may name them and get transitions
    between them inserted, reasoned with the built-in humanoid's support groups)."""
    from ..character import load_character
    from ..movement_file import movement_from_dict, read_movement_file
    from .jump import Jump
    from .posture import Bow, Squat, WeightShift
    from .seat import SitDown, StandUp
    from .side_step import StepLeft, StepRight
    from .stand import Stand
    from .turn import Turn
    from .walk import Walk
    out = {m.name: m for m in (Stand(), Walk(), Jump(), Squat(), Bow(), WeightShift(), StepLeft(), StepRight(),
                               SitDown(), StandUp(), Turn())}
    files = {p: read_movement_file(p) for p in sorted(pathlib.Path(__file__).parent.glob("*.toml"))}
    humanoid = load_character("humanoid")
    for compound in (False, True):
        for path, (data, text) in files.items():
            if ("track" in data) == compound:
                m = movement_from_dict(data, path, out, text, humanoid)
                out[m.name] = m
    return out


def library() -> dict:
    """The library's movements by name (loaded once; a fresh dict each call)."""
    return dict(_load())
