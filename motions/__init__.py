"""warpanim's motion library (installed as ``warpanim.motions``): the paper's data bank.

Each ``*.toml`` file here is a movement (warpanim/movement_file.py); compounds may name the
others. Movements that need code (feedback from the state at every tick) are Python classes:
``stand`` (stand.py). ``library()`` loads them all: {name: movement}. ``warpanim motions list | show NAME``.
"""

from __future__ import annotations

import functools
import pathlib
import tomllib


@functools.lru_cache(maxsize=1)
def _load() -> dict:
    """Elementary movements first, then the compounds (which may name them and get transitions
    between them inserted, reasoned with the built-in humanoid's support groups)."""
    from ..character import load_character
    from ..movement_file import load_movement
    from .stand import Stand
    out = {"stand": Stand()}
    paths = sorted(pathlib.Path(__file__).parent.glob("*.toml"))
    compound = {p: "track" in tomllib.loads(p.read_text()) for p in paths}
    humanoid = load_character("humanoid")
    for path in [p for p in paths if not compound[p]] + [p for p in paths if compound[p]]:
        m = load_movement(path, out, humanoid)
        out[m.name] = m
    return out


def library() -> dict:
    """The library's movements by name (loaded once; a fresh dict each call)."""
    return dict(_load())
