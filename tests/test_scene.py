"""Scene files, wa.run and the warpanim command: parsing, every error with file and line, a run
end to end on the CPU that writes a USD stage read back against forward kinematics."""

import pathlib
import re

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


def test_shipped_scenes_are_valid():
    shipped = sorted(SCENES.glob("*.toml"))
    assert {p.name for p in shipped} >= {"demo.toml", "arms_crowd.toml"}
    for path in shipped:
        assert wa.scene.validate(path) == [], path


def test_scene_runs_end_to_end(tmp_path):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom, UsdSkel
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    scene = wa.load_scene(path)
    g = scene.groups[0]
    assert g.count == 4 and np.allclose(g.params["angle"], np.linspace(0.5, 2.0, 4))
    assert np.all(np.abs(g.offsets[:, :2]) <= 2) and len(scene.contact.boxes) == 1
    assert scene.contact.implicit_damping  # the default, as ContactParams'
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
    assert "  angle float   [0.2, 2.8]" in shown and "nominal duration: 1.5 s" in shown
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


ARM_XML = """<mujoco><worldbody><body name="arm" pos="0 0 1"><joint name="shoulder" axis="0 1 0" range="-150 150"/>
<geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04" mass="2"/></body></worldbody>
<actuator><motor joint="shoulder" ctrlrange="-50 50"/></actuator></mujoco>"""

FULL = """version = 1
name = "full"
[simulation]
dt = 0.002
duration = 0.3
fps = 10
gravity = [0.0, 0.0, -9.0]
tick = 0.01
[environment]
ground = true
ground_z = 0.0
friction = 0.7
stiffness = 90000.0
damping = 150.0
implicit_damping = false
[[environment.box]]
center = [5.0, 0.0, 0.5]
size = [1.0, 1.0, 1.0]
[[environment.steps]]
start = [0.0, 6.0]
yaw = 90
count = 3
rise = 0.2
run = 0.3
width = 1.0
[[environment.ramp]]
start = [-6.0, 0.0]
yaw = 0
length = 4.0
width = 2.0
angle = 15
[[characters]]
name = "adults"
model = "humanoid"
count = 3
placement = { kind = "random", min = [-3, -3], max = [3, 3], seed = 1, heading = 45 }
[characters.variation]
body_scale = { normal = [1.0, 0.05], seed = 2 }
mass_scale = [1.0, 1.1, 0.9]
strength_scale = 1.2
[characters.script]
movement = "raise_arms"
params = { angle = [0.5, 1.0, 1.5], hold = { uniform = [0.1, 0.2], seed = 3 } }
[[characters]]
name = "arms"
model = "arm.xml"
count = 2
placement = { kind = "grid", spacing = 2.0, origin = [0, -8] }
[characters.script.inline]
name = "lift"
duration = 0.2
[characters.script.inline.params.to]
type = "float"
domain = [-1.0, 1.0]
default = 0.5
[[characters.script.inline.keys]]
dof = "shoulder"
times = [0.2]
values = ["to"]
[characters.script]
params = { to = { linspace = [-0.5, 0.5] } }
[[push]]
characters = "adults"
body = "pelvis"
at = 0.1
duration = 0.1
force = 20.0
direction = [0.0, 1.0, 0.0]
[[push]]
characters = "adults"
at = 0.2
direction = "random"
seed = 4
[output]
usd = "out/full.usdc"
bvh = "out/full.bvh"
bvh_instance = 1
video = "out/full.mp4"
"""


def test_every_key_of_a_full_scene_parses_and_runs(tmp_path):
    (tmp_path / "arm.xml").write_text(ARM_XML)
    path = tmp_path / "full.toml"
    path.write_text(FULL)
    scene = wa.load_scene(path)
    assert (scene.dt, scene.duration, scene.fps, scene.tick) == (0.002, 0.3, 10.0, 0.01)
    assert np.allclose(scene.gravity, [0, 0, -9.0])
    c = scene.contact
    assert (c.friction, c.stiffness, c.damping, c.implicit_damping) == (0.7, 90000.0, 150.0, False)
    assert len(c.boxes) == 1 + 3 + 1
    # the ramp's top face rises from the ground at its start to length sin(angle) at its far end
    centre, half, quat = c.boxes[-1]
    from warpanim.rotations import matrix
    R = matrix(quat)
    near = centre + R @ (half * [-1, 1, 1])
    far = centre + R @ (half * [1, 1, 1])
    np.testing.assert_allclose([near[0], near[2]], [-6.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(far[2], 4.0 * np.sin(np.radians(15)), atol=1e-9)
    # the third step's tread is 0.6 m up, 0.75 m along +Y from the start
    centre, half, _ = c.boxes[3]
    np.testing.assert_allclose(centre[:2], [0.0, 6.75], atol=1e-9)
    assert centre[2] + half[2] == pytest.approx(0.6)
    adults, arms = scene.groups
    assert np.allclose(adults.heading, np.radians(45)) and np.all(np.abs(adults.offsets[:, :2]) <= 3)
    assert np.allclose(adults.variation["mass_scale"], [1.0, 1.1, 0.9])
    assert np.allclose(adults.variation["strength_scale"], 1.2)
    assert np.allclose(arms.offsets[:, 1], -8) and np.allclose(arms.params["to"], [-0.5, 0.5])
    assert scene.pushes[0].body == "pelvis" and np.allclose(scene.pushes[0].force, [0, 20, 0])
    assert scene.pushes[1].body == "torso" and np.allclose(np.linalg.norm(scene.pushes[1].force, axis=1), 100)
    res = wa.run(scene, device="cpu", progress=False)
    assert [r.num_instances for r in res.results] == [3, 2]
    assert res.status.shape == (5,) and len(res.times) == 4
    with pytest.raises(ValueError, match="different models"):
        res.q
    assert set(res.events["instance"]) == {0, 1, 2, 3, 4}
    wa.export_usd(res, tmp_path / "again.usda")  # DESIGN.md: wa.export_usd(result, path)
    assert list(res.results[1].status) == [1, 1]
    np.testing.assert_allclose(res.results[1].q[-1, :, 0], [-0.5, 0.5], atol=0.05)  # the arms reached
    from pxr import Usd, UsdValidation
    stage = Usd.Stage.Open(str(tmp_path / "out" / "full.usdc"))
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    assert [e.GetMessage() for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error] == []
    assert len([p for p in stage.Traverse() if p.GetName().startswith("Box_")]) == 5
    assert stage.GetPrimAtPath("/World/adults/c_0002").IsInstance()
    assert stage.GetPrimAtPath("/World/arms/c_0001").IsInstance()
    assert (tmp_path / "out" / "full.bvh").is_file()
    import imageio.v2 as imageio
    assert len([f for f in imageio.get_reader(tmp_path / "out" / "full.mp4")]) == 4  # frames at 0, 0.1, 0.2, 0.3 s
    # --instances and --seed: other counts, another random draw
    again = wa.load_scene(path, seed=1)
    assert not np.allclose(again.groups[0].offsets, adults.offsets)
    with pytest.raises(wa.SceneError, match="mass_scale: a list gives one number per instance: 5 numbers"):
        wa.load_scene(path, instances=5)  # the lists in the file are for 3


BASE = """version = 1
[[characters]]
count = 3
"""


@pytest.mark.parametrize("extra, match", [
    ("[environment]\nground = \"yes\"\n", "environment.ground: must be true or false"),
    ("[environment]\nimplicit_damping = 1\n", "environment.implicit_damping: must be true or false"),
    ("[[environment.box]]\nsize = [1, -1, 1]\n", r"environment.box\[0\].size: every size must be > 0"),
    ("[[environment.steps]]\ncount = 0\n", r"environment.steps\[0\].count: must be an integer >= 1"),
    ("[[environment.ramp]]\nangle = 60\n", r"environment.ramp\[0\].angle: must be a number > 0, <= 45"),
    ("[simulation]\ntick = 0.0001\n", "simulation.tick: must be a number >= 0.001"),
    ("[characters.placement]\nkind = \"random\"\nmin = [1, 1]\nmax = [0, 2]\n", "placement.max: must exceed min"),
    ("[characters.placement]\nheading = \"north\"\n", "heading: must be an angle in degrees or \"random\""),
    ("[characters.variation]\nmass_scale = [1, 2]\n", "mass_scale: a list gives one number per instance: 3"),
    ("[characters.variation]\nbody_scale = 20\n", r"body_scale: values must lie in \(0, 10\]"),
    ("[characters.variation]\nbodyscale = 1\n", "variation.bodyscale: unknown key; did you mean 'body_scale'"),
    ("[characters.script]\nmovement = \"raise_arm\"\n", "no library movement 'raise_arm'; did you mean 'raise_arms'"),
    ("[characters.script]\nmovement = \"raise_arms\"\nparams = { angle = 5 }\n", "angle.*outside the domain"),
    ("[characters.script]\nmovement = \"raise_arms\"\nparams = { angel = 1 }\n", "did you mean 'angle'"),
    ("[characters.script]\nparams = { angle = 1 }\n", "parameters need a movement"),
    ("[[push]]\nbody = \"tail\"\n", r"push\[0\].body: 'tail' is not a body"),
    ("[[push]]\ndirection = [0, 0, 0]\n", "direction: must be a non-zero vector"),
    ("[[characters]]\nname = \"group0\"\n", "'group0' names two groups"),
    ("[[characters]]\nmodel = \"nothing.xml\"\n", r"characters\[1\].model: "),
    ("[output]\nvideo = \"x.avi\"\n", "output.video: must be a file name ending in .mp4"),
    ("[output]\nusd = 3\n", "output.usd: must be a file name ending in .usd"),
    ("stuff = 1\n", "stuff: unknown key"),
])
def test_scene_errors(tmp_path, extra, match):
    path = tmp_path / "s.toml"
    path.write_text(BASE + extra)
    problems = wa.scene.validate(path)
    assert any(re.search(match, p) for p in problems), problems
    assert all(p.startswith(str(path)) for p in problems)
