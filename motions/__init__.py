"""warpanim's motion library (installed as ``warpanim.motions``): the paper's data bank.

Each ``*.toml`` file here is a movement (warpanim/movement_file.py); compounds may name the
others. ``library()`` loads them all: {name: movement}. ``warpanim motions list | show NAME``.
"""

from __future__ import annotations

import functools
import pathlib


@functools.lru_cache(maxsize=1)
def _load() -> dict:
    from ..movement_file import load_movement
    out = {}
    for path in sorted(pathlib.Path(__file__).parent.glob("*.toml")):
        m = load_movement(path, out)
        out[m.name] = m
    return out


def library() -> dict:
    """The library's movements by name (loaded once; a fresh dict each call)."""
    return dict(_load())
