"""Scene files, wa.run and the warpanim command: parsing, every error with file and line, a run
end to end on the CPU that writes a USD stage read back against forward kinematics."""

import pathlib

import numpy as np
import pytest

import warpanim as wa
from warpanim.cli import main

SCENES = pathlib.Path(wa.__file__).parent / "scenes"
MOTIONS = pathlib.Path(wa.__file__).parent / "motions"

SMALL = f"""version = 1
[simulation]
dt = 0.001
duration = 0.6
fps = 20
[environment]
friction = 0.8
[[environment.box]]
center = [0.0, -3.0, 0.2]
size = [1.0, 1.0, 0.4]
yaw = 30
[[characters]]
name = "a"
count = 4
placement = {{ kind = "random", min = [-2, -2], max = [2, 2], seed = 3, heading = "random" }}
[characters.variation]
body_scale = [0.9, 1.0, 1.05, 1.1]
[characters.script]
movement = "{MOTIONS / 'raise_arms.toml'}"
params = {{ angle = {{ linspace = [0.5, 2.0] }}, time = 0.2, hold = 0.05 }}
[[push]]
characters = "a"
body = "torso"
at = 0.1
duration = 0.1
force = 30
direction = "random"
[output]
usd = "out/small.usda"
npz = "out/small.npz"
bvh = "out/small.bvh"
bvh_instance = 2
"""


def test_shipped_scene_is_valid():
    assert wa.scene.validate(SCENES / "arms_crowd.toml") == []


def test_scene_runs_end_to_end(tmp_path):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom, UsdSkel
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    scene = wa.load_scene(path)
    g = scene.groups[0]
    assert g.count == 4 and np.allclose(g.params["angle"], np.linspace(0.5, 2.0, 4))
    assert np.all(np.abs(g.offsets[:, :2]) <= 2) and len(scene.contact.boxes) == 1
    res = wa.run(scene, device="cpu", progress=False)
    r = res.results[0]
    assert list(r.status) == [1, 1, 1, 1], res.summary()
    np.testing.assert_allclose(r.times, np.arange(13) / 20)
    assert np.allclose(r.character.body_scale, [0.9, 1.0, 1.05, 1.1])
    for f in ("small.usda", "small.npz", "small.bvh"):
        assert (tmp_path / "out" / f).is_file()
    stage = Usd.Stage.Open(str(tmp_path / "out" / "small.usda"))
    cache = UsdSkel.Cache()
    inst = stage.GetPrimAtPath("/World/a/c_0003")
    cache.Populate(UsdSkel.Root(inst), Usd.TraverseInstanceProxies())
    query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/World/a/c_0003/Skel")))
    W = np.array(query.ComputeJointWorldTransforms(UsdGeom.XformCache(12)))
    fk = wa.dynamics.forward_kinematics(r.character, r.q[12])[3]
    np.testing.assert_allclose(W[:, 3, :3], fk[:, :3], atol=1e-5)
    assert np.abs(r.q[12, :, 0] - r.q[0, :, 0]).max() > 1e-3  # the push moved them


BAD = """version = 1
[simulation]
dt = 0.001
durtion = 2.0
fps = 5000
[[characters]]
count = 0
placement = { kind = "circle" }
[characters.variation]
body_scale = { uniform = [0.9] }
[characters.script]
movement = "nowhere.toml"
[[push]]
characters = "b"
[output]
usd = "out/x.png"
"""


def test_every_problem_is_reported_with_its_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD)
    problems = wa.scene.validate(path)
    text = "\n".join(problems)
    for expect in (f"{path}:4: simulation.durtion: unknown key; did you mean 'duration'?",
                   f"{path}:5: simulation.fps: must be a number > 0, <= 1000",
                   f"{path}:7: characters[0].count: must be an integer >= 1, got 0",
                   "characters[0].placement.kind: must be \"grid\" or \"random\", got 'circle'",
                   "characters[0].variation.body_scale.uniform: must be a list of 2 numbers",
                   "characters[0].script.movement: ", "nowhere.toml: no such movement file",
                   "push[0].characters: names no character group (groups: group0)",
                   "output.usd: must be a file name ending in .usd or .usda or .usdc, got 'out/x.png'"):
        assert expect in text, f"missing: {expect}\n{text}"
    with pytest.raises(wa.SceneError) as e:
        wa.load_scene(path)
    assert e.value.problems == problems
    (tmp_path / "v.toml").write_text("[simulation]\ndt = 0.001\n[[characters]]\n")
    assert any("version: must be 1" in p for p in wa.scene.validate(tmp_path / "v.toml"))
    (tmp_path / "t.toml").write_text("version = [\n")
    assert "not valid TOML" in wa.scene.validate(tmp_path / "t.toml")[0]


def test_cli_exit_codes(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(BAD)
    assert main(["validate", str(bad)]) == 2
    assert "problems in" in capsys.readouterr().err
    assert main(["run", str(bad)]) == 2  # refused before any work
    assert not (tmp_path / "out").exists()
    assert main(["validate", str(SCENES / "arms_crowd.toml")]) == 0
    small = tmp_path / "small.toml"
    small.write_text(SMALL)
    assert main(["run", str(small), "--device", "cpu", "--quiet", "--out", str(tmp_path / "o.usdc")]) == 0
    assert (tmp_path / "o.usdc").is_file()
    assert "4 done" in capsys.readouterr().out


def test_cli_motions_and_export(tmp_path, capsys):
    assert main(["motions", "list"]) == 0
    assert "raise_arms" in capsys.readouterr().out
    assert main(["motions", "show", "raise_arms"]) == 0
    shown = capsys.readouterr().out
    assert "angle        float   [0.2, 2.8]" in shown and "nominal duration: 1.5 s" in shown
    assert main(["motions", "show", "raise_arm"]) == 2
    assert "did you mean 'raise_arms'" in capsys.readouterr().err
    small = tmp_path / "small.toml"
    small.write_text(SMALL)
    assert main(["run", str(small), "--device", "cpu", "--quiet"]) == 0
    npz = tmp_path / "out" / "small.npz"
    assert main(["export", str(npz), "--usd", str(tmp_path / "again.usda"), "--bvh", str(tmp_path / "again.bvh"),
                 "--instance", "1"]) == 0
    back = wa.Result.load(npz)
    assert np.allclose(back.character.body_scale, [0.9, 1.0, 1.05, 1.1])
    assert (tmp_path / "again.usda").read_text().count("def SkelAnimation") == 4
    assert main(["export", str(npz)]) == 2
