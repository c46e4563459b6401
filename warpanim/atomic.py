"""Atomic writes: a result appears at its path complete, or not at all.

    with atomic_path("out/demo.usda") as tmp:   # tmp: a file beside the target, same suffix
        write(tmp)
    # renamed onto the target only if the block finished; an exception removes tmp
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile


@contextlib.contextmanager
def atomic_path(target):
    target = pathlib.Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    tmp = pathlib.Path(tmp)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a result is an ordinary file
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
