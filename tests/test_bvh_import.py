"""BVH import: any Euler order, against analytic rotations, warpanim's own export and errors."""

import numpy as np
import pytest

import warpanim as wa
from warpanim.bvh import BVHError, Z_UP_TO_Y_UP, read_bvh
from warpanim.rotations import matrix


def _rot(axis, deg):
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return {"X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def _two_joint_clip(order, angles):
    chans = " ".join(f"{a}rotation" for a in order)
    frames = "\n".join(f"1 2 3 {a:.15g} {b:.15g} {c:.15g} {d:.15g} {e:.15g} {f:.15g}" for a, b, c, d, e, f in angles)
    return f"""HIERARCHY
ROOT hips
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {chans}
  JOINT knee
  {{
    OFFSET 0 -0.5 0
    CHANNELS 3 {chans}
    End Site
    {{
      OFFSET 0 -0.4 0
    }}
  }}
}}
MOTION
Frames: {len(angles)}
Frame Time: 0.04
{frames}
"""


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YXZ", "ZYX"])
def test_any_euler_order_composes_in_file_order(tmp_path, order, rng):
    angles = rng.uniform(-80, 80, (5, 6))
    p = tmp_path / "c.bvh"
    p.write_text(_two_joint_clip(order, angles))
    clip = read_bvh(p)
    assert clip.names == ["hips", "knee"] and list(clip.parent) == [-1, 0] and clip.frame_time == 0.04
    P, W = clip.world()
    for f, a in enumerate(angles):
        R0 = _rot(order[0], a[0]) @ _rot(order[1], a[1]) @ _rot(order[2], a[2])
        R1 = _rot(order[0], a[3]) @ _rot(order[1], a[4]) @ _rot(order[2], a[5])
        np.testing.assert_allclose(W[f, 0], R0, atol=1e-12)
        np.testing.assert_allclose(W[f, 1], R0 @ R1, atol=1e-12)
        np.testing.assert_allclose(P[f, 0], [1, 2, 3])
        np.testing.assert_allclose(P[f, 1], np.array([1, 2, 3]) + R0 @ [0, -0.5, 0], atol=1e-12)


def test_reads_warpanims_own_export(humanoid, tmp_path, device):
    sim = wa.Simulation(humanoid, 1, fps=25, device=device)
    sim.set_keys("knee_flex_l", [0.2, 0.4], [[0.9, 0.3]])
    sim.set_keys("shoulder_abd_r", [0.3], [[1.0]])
    sim.push("torso", [40.0, 20, 0], start=0.05, duration=0.1)
    sim.step(400)
    res = wa.Result.from_simulation(sim)
    wa.export_bvh(res, tmp_path / "own.bvh")
    clip = read_bvh(tmp_path / "own.bvh")
    assert clip.names == humanoid.body_names and len(clip.frames) == len(res.times)
    P, W = clip.world()
    x = wa.dynamics.forward_kinematics(humanoid, res.q[:, 0]).astype(float)  # [F, nbody, 7]
    np.testing.assert_allclose(P, x[..., :3] @ Z_UP_TO_Y_UP.T, atol=2e-5)
    np.testing.assert_allclose(W, Z_UP_TO_Y_UP @ matrix(x[..., 3:]) @ Z_UP_TO_Y_UP.T, atol=2e-4)


@pytest.mark.parametrize("edit, match", [
    (lambda t: t.replace("HIERARCHY", "HIERARCHIE"), r":1: expected 'HIERARCHY'"),
    (lambda t: t.replace("Zrotation", "Wrotation", 1), r":5: unknown channel 'Wrotation'"),
    (lambda t: t.replace("OFFSET 0 -0.5 0", "OFFSET 0 x 0"), r":8: OFFSET must be a number"),
    (lambda t: t.replace("Frames: 2", "Frames: 3"), "3 frames of 9 channels need 27 numbers, got 18"),
    (lambda t: t.replace("Frame Time: 0.04", "Frame Time: 0"), "Frame Time must be > 0"),
    (lambda t: t[: t.index("MOTION")], "ends early"),
])
def test_errors_name_the_file_and_line(tmp_path, edit, match):
    p = tmp_path / "bad.bvh"
    p.write_text(edit(_two_joint_clip("ZXY", np.zeros((2, 6)))))
    with pytest.raises(BVHError, match=match):
        read_bvh(p)
