"""Exports: USD (checked by usd-core's UsdValidation and read back through UsdSkel.Cache), BVH
(read back by a reader written here), NPZ, and atomic writes. The reference for joint motion
is warpanim's forward kinematics, itself checked against MuJoCo (test_dynamics.py)."""

import numpy as np
import pytest

import warpanim as wa
import warpanim.usd  # noqa: F401  (wa.usd.STATUS_COLOR)
from warpanim.bvh import Z_UP_TO_Y_UP

pxr = pytest.importorskip("pxr")
from pxr import Usd, UsdGeom, UsdSkel, UsdValidation  # noqa: E402


@pytest.fixture(scope="module")
def result():
    ch = wa.load_character("humanoid").with_variants(body_scale=[0.9, 1.1])
    sim = wa.Simulation(ch, 3, dt=1e-3, fps=30, device="cpu")
    q = sim.q.copy()
    q[:, 0] = [0.0, 1.0, 2.0]
    sim.set_state(q, np.zeros((3, ch.nv)))
    for dof, v in (("shoulder_flex_r", 1.2), ("elbow_flex_l", 1.0), ("hip_flex_l", 0.5), ("spine_rot", 0.3)):
        sim.set_keys(dof, [0.3], np.full((3, 1), v))
    sim.step(400)
    return wa.Result.from_simulation(sim)


def _quat_err(a, b):
    return 1 - np.abs(np.sum(a * b, -1))


def test_usd_stage_validates_and_joints_match_forward_kinematics(result, tmp_path):
    path = tmp_path / "crowd.usda"
    wa.export_usd(result, path, contact=wa.ContactParams(boxes=[((3, 0, 0.2), (0.5, 0.5, 0.2))]))
    stage = Usd.Stage.Open(str(path))
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = [e.GetMessage() for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert errors == []
    assert UsdGeom.GetStageUpAxis(stage) == "Z" and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == stage.GetFramesPerSecond() == 30
    F = len(result.times)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, F - 1) and F == 13
    cache = UsdSkel.Cache()
    ch = result.character
    for i in range(3):
        inst = stage.GetPrimAtPath(f"/World/humanoid/c_{i:04d}")
        assert inst.IsInstance()
        cache.Populate(UsdSkel.Root(inst), Usd.TraverseInstanceProxies())
        query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath(f"/World/humanoid/c_{i:04d}/Skel")))
        assert [str(j).split("/")[-1] for j in query.GetJointOrder()] == ch.body_names
        for f in (0, 6, F - 1):
            W = np.array(query.ComputeJointWorldTransforms(UsdGeom.XformCache(f)))
            fk = wa.dynamics.forward_kinematics(ch, result.q[f])[i]
            np.testing.assert_allclose(W[:, 3, :3], fk[:, :3], atol=1e-5)
            scale = np.linalg.norm(W[:, 0, :3], axis=1)
            np.testing.assert_allclose(scale, ch.body_scale[i % 2], rtol=1e-3)  # the body scale, half precision
            rot = np.array([[q.GetReal(), *q.GetImaginary()] for q in
                            (pxr.Gf.Matrix4d(*(W[j] / np.r_[scale[j], scale[j], scale[j], 1][:, None]).ravel())
                             .ExtractRotationQuat() for j in range(len(W)))])
            assert _quat_err(rot, fk[:, 3:]).max() < 1e-6
    moving = wa.dynamics.forward_kinematics(ch, result.q[-1])[0, :, :3] - wa.dynamics.forward_kinematics(
        ch, result.q[0])[0, :, :3]
    assert np.abs(moving).max() > 0.1  # the arm did move: the comparison is not of a still pose
    assert stage.GetPrimAtPath("/World/Box_0").IsA(UsdGeom.Cube)


def test_usd_two_models_side_by_side(result, tmp_path):
    arm = _arm(tmp_path)
    q = np.linspace(-0.5, 0.5, len(result.times))[:, None, None] * np.ones((1, 2, 1))
    other = wa.Result(arm, result.times, q, np.array([1, 2]), result.fps)
    wa.export_usd([result, other], tmp_path / "two.usdc")
    stage = Usd.Stage.Open(str(tmp_path / "two.usdc"))
    assert stage.GetPrimAtPath("/World/arm/c_0001").IsInstance()
    assert stage.GetPrimAtPath("/World/humanoid/c_0002").IsInstance()
    color = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/World/arm/c_0001")).GetPrimvar("displayColor").Get()
    assert tuple(color[0]) == pytest.approx(wa.usd.STATUS_COLOR[2])  # the failed instance stands out


def test_bvh_reads_back_to_the_same_motion(result, tmp_path):
    for i in (0, 1):
        path = tmp_path / f"i{i}.bvh"
        wa.export_bvh(result, path, instance=i)
        clip = wa.read_bvh(path)  # checked against analytic rotations in test_bvh_import.py
        assert clip.names == result.character.body_names
        assert clip.frame_time == pytest.approx(1 / 30, abs=1e-6) and len(clip.frames) == len(result.times)
        positions, _ = clip.world()
        for f in range(len(clip.frames)):
            fk = wa.dynamics.forward_kinematics(result.character, result.q[f])[i, :, :3]
            np.testing.assert_allclose(positions[f], fk @ Z_UP_TO_Y_UP.T, atol=2e-5)


def test_npz_round_trip(result, tmp_path):
    result.save(tmp_path / "run.npz")
    back = wa.Result.load(tmp_path / "run.npz", result.character)
    np.testing.assert_array_equal(back.q, result.q)
    np.testing.assert_array_equal(back.status, result.status)
    assert back.fps == result.fps
    with pytest.raises(ValueError, match="other DOFs"):
        wa.Result.load(tmp_path / "run.npz", _arm(tmp_path))


def _arm(tmp_path):
    p = tmp_path / "arm.xml"
    p.write_text('<mujoco><worldbody><body><joint name="j" axis="0 1 0" range="-1 1"/>'
                 '<geom type="sphere" size="0.1"/></body></worldbody></mujoco>')
    return wa.load_character(p)


def test_interrupted_export_leaves_nothing_behind(result, tmp_path, monkeypatch):
    import warpanim.usd as E
    target = tmp_path / "out" / "crowd.usda"
    target.parent.mkdir()
    target.write_text("the previous result")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(E, "_environment", boom)  # dies after the characters, before the save
    with pytest.raises(KeyboardInterrupt):
        wa.export_usd(result, target)
    assert target.read_text() == "the previous result"  # untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["crowd.usda"]  # no temporary left
    monkeypatch.undo()
    wa.export_usd(result, target)
    assert Usd.Stage.Open(str(target)).GetPrimAtPath("/World/humanoid/c_0000")
    assert oct(target.stat().st_mode & 0o777) != oct(0o600)
