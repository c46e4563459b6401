"""Error hints for a misspelt name: the closest allowed one, or the list of them."""

from __future__ import annotations

import difflib


def did_you_mean(name: str, options, label: str = "allowed", prefix: str = "", extra: str = "") -> str:
    """"; did you mean 'X'?" for the option closest to name, else " (label: a, b, c)"."""
    options = list(options)
    close = difflib.get_close_matches(name, options, n=1)
    if close:
        return f"; did you mean '{prefix}{close[0]}'?"
    return f" ({label}: {', '.join(options) or 'none'}{extra})"
