import os
import pathlib
import sys
import zlib

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # tests/mjref.py


@pytest.fixture(scope="session")
def device():
    """The Warp device under test: the CPU unless WARPANIM_TEST_DEVICE names another (e.g. cuda:0)."""
    return os.environ.get("WARPANIM_TEST_DEVICE", "cpu")


@pytest.fixture
def rng(request):
    """A generator seeded from the test's name: reproducible, different per test."""
    return np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))


@pytest.fixture(scope="session")
def humanoid():
    import warpanim as wa
    return wa.load_character("humanoid")


@pytest.fixture
def write_mjcf(tmp_path):
    """Write MJCF text to a file and return its path."""
    def write(text, name="model.xml"):
        p = tmp_path / name
        p.write_text(text)
        return p
    return write
