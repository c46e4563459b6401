"""Preview videos: the right number of frames, not blank, failed instances in red; the render
thread fed while the simulation runs; nothing left behind when a run is interrupted."""

import numpy as np
import pytest

import warpanim as wa

pytest.importorskip("pyrender")
imageio = pytest.importorskip("imageio.v2")
from warpanim.render import Preview  # noqa: E402


@pytest.fixture(scope="module")
def standing():
    ch = wa.load_character("humanoid")
    sim = wa.Simulation(ch, 2, dt=1e-3, fps=25, device="cpu")
    q = sim.q.copy()
    q[1, 1] = 1.5
    sim.set_state(q, np.zeros((2, ch.nv)))
    sim.set_keys("shoulder_flex_r", [0.2], np.full((2, 1), 1.4))
    sim.step(400)
    return ch, sim.frames()[1]


def test_video_has_every_frame_and_colours_by_status(standing, tmp_path):
    ch, frames = standing
    path = tmp_path / "v.mp4"
    with Preview(path, 25, [ch], ((-1, -1), (1, 2.5)), size=(320, 192), frames_dir=tmp_path / "png") as video:
        for f in frames:
            video.feed(0, f, np.array([1, 2]))  # instance 1 failed
    got = [f for f in imageio.get_reader(path)]
    assert len(got) == len(frames) == 11
    assert all(f.shape == (192, 320, 3) and f.std() > 10 for f in got)  # not blank
    png = imageio.imread(tmp_path / "png" / "frame_00010.png")
    r, g, b = (png[..., k].astype(int) for k in range(3))
    red, blue = (r > g + 60) & (r > b + 60), (b > r + 40) & (b > g + 10)
    assert red.sum() > 100 and blue.sum() > 100  # the failed one stands out from the done one
    assert np.abs(got[10].astype(int) - got[0].astype(int)).max() > 40  # the arm moved


def test_interrupted_preview_leaves_nothing_behind(standing, tmp_path):
    ch, frames = standing
    path = tmp_path / "v.mp4"
    with pytest.raises(KeyboardInterrupt):
        with Preview(path, 25, [ch], ((-1, -1), (1, 1))) as video:
            video.feed(0, frames[0], np.array([0, 0]))
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_osmesa_fall_back_renders(tmp_path):
    """Where there is no EGL: OSMesa, with the PyOpenGL pyrender pins (run in a fresh process,
    since the platform is chosen before pyrender is imported)."""
    import ctypes.util
    import os
    import subprocess
    import sys
    if not ctypes.util.find_library("OSMesa"):
        pytest.skip("libOSMesa is not installed (.ci/run installs it)")
    code = f"""
import numpy as np, warpanim as wa
from warpanim.render import Preview
ch = wa.load_character("humanoid")
sim = wa.Simulation(ch, 1, fps=25, device="cpu")
sim.step(80)
with Preview({str(tmp_path / 'o.mp4')!r}, 25, [ch], ((-1, -1), (1, 1)), size=(160, 96)) as v:
    for f in sim.frames()[1]:
        v.feed(0, f, np.array([1]))
"""
    env = dict(os.environ, PYOPENGL_PLATFORM="osmesa")
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=tmp_path, timeout=300)
    frames = [f for f in imageio.get_reader(tmp_path / "o.mp4")]
    assert len(frames) == 3 and frames[-1].std() > 10
