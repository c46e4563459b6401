"""From a BVH clip to movements: retargeting, key extraction, the movement files and their replay."""

import subprocess
import sys

import numpy as np
import pytest

import warpanim as wa
from warpanim.extract import extract, fewest_keys, parse_tolerance, segment_cuts
from warpanim.splines import values_at as _spline_values


@pytest.fixture(scope="module")
def clip(humanoid, tmp_path_factory):
    """A standing humanoid moving its arms, head and trunk (no fall): recorded, exported as BVH."""
    sim = wa.Simulation(humanoid, 1, fps=50)
    sim.set_keys("shoulder_flex_r", [0.5, 1.1, 1.6], [[1.3, 0.4, 0.9]])
    sim.set_keys("elbow_flex_r", [0.6, 1.4], [[1.2, 0.3]])
    sim.set_keys("shoulder_abd_l", [0.7, 1.6], [[0.9, 0.2]])
    sim.set_keys("neck_rot", [0.8], [[0.5]])
    sim.set_keys("spine_rot", [1.0], [[0.25]])
    sim.step(2000)
    res = wa.Result.from_simulation(sim)
    path = tmp_path_factory.mktemp("clip") / "wave.bvh"
    wa.export_bvh(res, path)
    return res, path


def test_retargeting_our_own_export_recovers_the_motion(humanoid, clip):
    res, path = clip
    rt = wa.retarget(wa.read_bvh(path), humanoid, wa.load_map(humanoid, "warpanim"))
    assert rt.scale == pytest.approx(1.0) and rt.error.max() < 1e-3
    x0 = wa.dynamics.forward_kinematics(humanoid, res.q[:, 0]).astype(float)
    x1 = wa.dynamics.forward_kinematics(humanoid, rt.q).astype(float)
    np.testing.assert_allclose(x1[..., :3], x0[..., :3], atol=1e-3)  # every body within 1 mm
    np.testing.assert_allclose(rt.q[:, 7:], res.q[:, 0, 7:], atol=0.03)  # joint angles, rad


def test_retargeting_a_scaled_turned_y_up_skeleton(humanoid, clip, tmp_path):
    """The same clip in centimetres, its skeleton facing +Z (another BVH convention), joints
    renamed as in the CMU map: retargeting must undo all three."""
    res, path = clip
    text = path.read_text()
    cmu = {v: k for k, v in wa.load_map(humanoid, "cmu").items()}
    head, motion = text.split("MOTION")
    for body, joint in cmu.items():
        head = head.replace(f" {body}\n", f" {joint}\n")
    import re
    head = re.sub(r"OFFSET (\S+) (\S+) (\S+)", lambda m: "OFFSET " + " ".join(f"{100 * float(v):.6f}" for v in (
        -float(m.group(3)), float(m.group(2)), float(m.group(1)))), head)  # x -> -z: yaw by 90 degrees
    lines = motion.strip().splitlines()
    frames = np.array([[float(v) for v in ln.split()] for ln in lines[2:]])
    # root channels: position (x, y, z) -> 100 (-z, y, x); rotations: the root turned by 90 deg about Y
    p = frames[:, :3].copy()
    frames[:, :3] = 100 * np.stack([p[:, 2] * 0 - p[:, 2], p[:, 1], p[:, 0]], 1)
    from warpanim.bvh import _axis_rotation, euler_zxy
    Rroot = _axis_rotation(2, np.radians(frames[:, 3])) @ _axis_rotation(0, np.radians(frames[:, 4])) @ \
        _axis_rotation(1, np.radians(frames[:, 5]))
    Ry = _axis_rotation(1, np.full(len(frames), -np.pi / 2))
    frames[:, 3:6] = np.degrees(euler_zxy(Ry @ Rroot @ np.swapaxes(Ry, 1, 2)))
    # the children's rotations are in their parents' frames, which turned with the root: conjugate them too
    col = 6
    for _ in range(len(humanoid.body_names) - 1):
        R = _axis_rotation(2, np.radians(frames[:, col])) @ _axis_rotation(0, np.radians(frames[:, col + 1])) @ \
            _axis_rotation(1, np.radians(frames[:, col + 2]))
        frames[:, col:col + 3] = np.degrees(euler_zxy(Ry @ R @ np.swapaxes(Ry, 1, 2)))
        col += 3
    out = tmp_path / "cmu.bvh"
    out.write_text(head + "MOTION\n" + "\n".join(lines[:2]) + "\n" + "\n".join(" ".join(f"{v:.6f}" for v in r)
                                                                             for r in frames) + "\n")
    rt = wa.retarget(wa.read_bvh(out), humanoid, wa.load_map(humanoid, "cmu"))
    assert rt.scale == pytest.approx(0.01, rel=1e-4)
    keep = [humanoid.body_names.index(b) for b in cmu]
    x0 = wa.dynamics.forward_kinematics(humanoid, res.q[:, 0]).astype(float)[:, keep]
    x1 = wa.dynamics.forward_kinematics(humanoid, rt.q).astype(float)[:, keep]
    np.testing.assert_allclose(x1[..., :3], x0[..., :3], atol=5e-3)


def test_fewest_keys_hold_the_tolerance_and_fall_as_it_grows(rng):
    t = np.linspace(0, 2, 101)
    p = 0.6 * np.sin(2.3 * t) + 0.2 * np.sin(7.1 * t + 0.4) + 0.05 * t
    v0 = 0.6 * 2.3 + 0.2 * 7.1 * np.cos(0.4) + 0.05
    counts = []
    for tol in (0.001, 0.003, 0.01, 0.03, 0.1):
        kt, kv, err = fewest_keys(t, p, v0, tol, max_keys=60)
        assert err <= tol
        assert np.abs(_spline_values(t, p[0], v0, kt, kv) - p).max() <= tol
        counts.append(len(kt))
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]
    assert fewest_keys(t, np.full_like(t, 0.3), 0.0, 0.01)[0].size == 0  # a still DOF: no keys


def test_extraction_holds_the_tolerance_on_every_dof(humanoid, clip):
    res, _ = clip
    for tol in (np.radians(0.5), np.radians(2)):
        segs = extract(res.times, res.q[:, 0], humanoid, tol)
        for s in segs:
            t = res.times[s.start:s.stop + 1] - res.times[s.start]
            for dof, (kt, kv) in s.keys.items():
                col = humanoid.qpos_column(dof)
                rec = res.q[s.start:s.stop + 1, 0, col]
                v0 = np.gradient(res.q[:, 0, col], res.times)[s.start]
                assert np.abs(_spline_values(t, rec[0], v0, kt, kv) - rec).max() <= tol + 1e-9
    n = [sum(len(k[0]) for s in extract(res.times, res.q[:, 0], humanoid, np.radians(d)) for k in s.keys.values())
         for d in (0.5, 2, 8)]
    assert n[0] > n[1] > n[2]


def test_segments_cut_at_contact_changes(humanoid):
    """A foot lifted and put down again: cuts where its contact changes."""
    times = np.arange(0, 2.0, 0.02)
    q = np.tile(humanoid.rest_pose()[0], (len(times), 1))
    lift = (times > 0.6) & (times < 1.3)
    q[lift, humanoid.qpos_column("hip_flex_l")] = 0.6
    q[lift, humanoid.qpos_column("knee_flex_l")] = 0.9
    cuts = segment_cuts(humanoid, times, q)
    assert cuts[0] == 0 and any(abs(times[c] - 0.62) < 0.03 for c in cuts) and any(abs(times[c] - 1.3) < 0.03
                                                                                  for c in cuts)
    segs = extract(times, q, humanoid, np.radians(1))
    lifted = [s for s in segs if 0.62 <= times[s.start] < 1.3]
    assert lifted and lifted[0].initial_support == ("right_foot",)


def test_extracted_movement_replays_close_to_the_clip(humanoid, clip, tmp_path):
    res, path = clip
    r = subprocess.run([sys.executable, "-m", "warpanim.cli", "extract", str(path), "--out", str(tmp_path / "m"),
                        "--tolerance", "1deg"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "map warpanim" in r.stdout
    move = wa.load_movement(tmp_path / "m" / "wave.toml")
    sim = wa.Simulation(humanoid, 1, fps=50)
    sched = wa.Scheduler(sim, move)
    sched.run(duration=res.times[-1])
    t, q = sim.frames()
    assert np.all(sched.status != 2), sched.why(0)
    n = min(len(q), len(res.q))
    moved = [humanoid.qpos_column(d)
             for d in ("shoulder_flex_r", "elbow_flex_r", "shoulder_abd_l", "neck_rot", "spine_rot")]
    clip_q, replay = res.q[:n, 0][:, moved], q[:n, 0][:, moved]
    rms = np.sqrt(((replay - clip_q) ** 2).mean())
    excursion = np.sqrt(((clip_q - clip_q[0]) ** 2).mean())
    # the muscles track the extracted keys as they tracked the original ones, with their own lag:
    # the replay is within 3 degrees RMS of the clip, under a tenth of how far the clip moves
    assert rms < np.radians(3) and rms < 0.1 * excursion, (rms, excursion)


def test_extract_errors(tmp_path):
    assert parse_tolerance("2deg") == pytest.approx(np.radians(2))
    assert parse_tolerance("0.03rad") == 0.03
    with pytest.raises(ValueError, match="2deg or 0.03rad"):
        parse_tolerance("two degrees")
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT x\n{\n OFFSET 0 0 0\n CHANNELS 1 Qrotation\n}\n")
    r = subprocess.run([sys.executable, "-m", "warpanim.cli", "extract", str(bad), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "bad.bvh:5: unknown channel 'Qrotation'" in r.stderr
