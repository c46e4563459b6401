"""Parameter sweeps: the design, errors, the local backend, resume, Ray with a lost worker."""

import importlib
import subprocess
import sys

import numpy as np
import pytest

import warpanim as wa
from warpanim.sweep_spec import Axis, SweepSpec, parse_axis

sw = importlib.import_module("warpanim.sweep")  # the module (wa.sweep is its function)

SCENE = """version = 1
name = "pushed"
[simulation]
duration = 0.4
[[characters]]
name = "standing"
[characters.variation]
body_scale = { uniform = [0.9, 1.1], seed = 3 }
[characters.script]
movement = "raise_arms"
params = { angle = 0.4, time = 0.2, hold = 0.1 }
[[push]]
characters = "standing"
at = 0.1
force = 60
[sweep]
method = "grid"
replicates = 2
[sweep.params]
"push.force" = { values = [0, 150, 300] }
"params.angle" = { range = [0.3, 0.9], steps = 2 }
"""


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "pushed.toml"
    p.write_text(SCENE)
    return p


def spec_of(scene, **kw):
    return wa.parse_sweep(wa.load_scene(scene).sweep, "sweep", **kw)


def test_grid_design_is_the_product_of_the_axes_with_replicates():
    s = SweepSpec((Axis("a", values=(1, 2, 3)), Axis("b", range=(0.0, 1.0), steps=2)), "grid", replicates=2)
    d = s.design()
    assert s.variants == 6 and s.rows == 12
    np.testing.assert_array_equal(d["variant"], np.repeat(np.arange(6), 2))
    np.testing.assert_array_equal(d["replicate"], np.tile([0, 1], 6))
    pairs = {(a, b) for a, b in zip(d["a"], d["b"])}
    assert pairs == {(a, b) for a in (1, 2, 3) for b in (0.0, 1.0)}


def test_latin_hypercube_fills_every_stratum_once():
    s = SweepSpec((Axis("a", range=(0.0, 10.0)), Axis("b", range=(1.0, 100.0), log=True)), "lhs", samples=50, seed=4)
    d = s.design()
    np.testing.assert_array_equal(np.sort((d["a"] / 10 * 50).astype(int)), np.arange(50))
    np.testing.assert_array_equal(np.sort((np.log10(d["b"]) / 2 * 50).astype(int)), np.arange(50))
    np.testing.assert_array_equal(SweepSpec(s.axes, "lhs", samples=50, seed=4).design()["a"], d["a"])
    assert not np.array_equal(SweepSpec(s.axes, "lhs", samples=50, seed=5).design()["a"], d["a"])
    r = SweepSpec(s.axes, "random", samples=2000, seed=1).design()
    assert 0 <= r["a"].min() and r["a"].max() < 10 and abs(r["a"].mean() - 5) < 0.3


@pytest.mark.parametrize("text, expect", [("0:4", {"range": (0.0, 4.0)}), ("0:4:5", {"range": (0.0, 4.0), "steps": 5}),
                                          ("a,b", {"values": ("a", "b")}), ("1,2.5,true", {"values": (1, 2.5, True)})])
def test_command_line_axes(text, expect):
    a = parse_axis("k", text, "--param", "random")
    for k, v in expect.items():
        assert getattr(a, k) == v


@pytest.mark.parametrize("sweep_toml, match", [
    ('[sweep]\nmethod = "sobol"\n[sweep.params]\n"push.force" = {values = [1]}', "method: must be one of grid"),
    ('[sweep]\n[sweep.params]\n"params.angel" = {values = [1]}', "did you mean 'params.angle'"),
    ('[sweep]\n[sweep.params]\n"params.angle" = {values = [9.0]}', "outside the domain"),
    ('[sweep]\n[sweep.params]\n"push[1].force" = {values = [1]}', "has 1 \\[\\[push\\]\\] table; add push 1"),
    ('[sweep]\n[sweep.params]\n"push.force" = {range = [0, 1]}', "a grid needs steps"),
    ('[sweep]\n[sweep.params]\n"variation.size" = {values = [1]}', "unknown variation 'size'"),
    ('[sweep]\n[sweep.params]\n"speed" = {values = [1]}', "not something a sweep can vary"),
    ('[sweep]\nreplicate = 2\n[sweep.params]\n"push.force" = {values = [1]}', "did you mean 'replicates'"),
    ('[sweep]\nmethod = "lhs"', "nothing to sweep"),
])
def test_sweep_errors_name_the_file_line_and_key(tmp_path, sweep_toml, match):
    p = tmp_path / "bad.toml"
    p.write_text(SCENE.split("[sweep]")[0] + sweep_toml + "\n")
    problems = wa.scene.validate(p)
    assert len(problems) == 1 and str(p) in problems[0] and ": sweep" in problems[0]
    assert __import__("re").search(match, problems[0]), problems[0]
    line = int(problems[0].split(":")[1])
    assert "sweep" in p.read_text().splitlines()[line - 1] or "=" in p.read_text().splitlines()[line - 1]


def test_a_row_gives_the_same_result_alone_or_in_any_batch(scene):
    plan = sw.Plan(scene, spec_of(scene))
    together = plan.run_batch(np.arange(12))
    alone = plan.run_batch(np.array([7]))
    pair = plan.run_batch(np.array([6, 7]))
    for k in sw.OUTCOMES:
        assert together[k][7] == alone[k][0] == pair[k][1], k


def test_local_sweep_applies_each_value_and_writes_the_table(scene, tmp_path):
    spec = spec_of(scene, batch=5)
    res = wa.sweep(scene, spec, tmp_path / "out", progress=False)
    t = res.table
    assert res.path.suffix == ".parquet" and res.plot.is_file() and res.batches == 3 and res.ran_batches == 3
    assert len(t["variant"]) == 12
    np.testing.assert_array_equal(t["variant"], np.repeat(np.arange(6), 2))
    # the pushes were applied with their swept force: 60 N x 0.2 s on a 60-80 kg body moves it
    # little; 300 N x 0.2 s a lot. The distance grows with the force, row by row.
    for a in (0.3, 0.9):
        d = [t["distance"][(t["push.force"] == f) & (t["params.angle"] == a)] for f in (0, 150, 300)]
        assert np.all(d[0] < d[1]) and np.all(d[1] < d[2])
    # replicates differ by the scene's own random draw (body scale), not by the swept values
    assert t["com_height_mean"][0] != t["com_height_mean"][1]
    back = sw.read_table(res.path)
    assert set(back) == set(t) and np.array_equal(back["work"], t["work"])
    assert any("12 rows" in line for line in res.summary())


def test_resume_runs_only_the_missing_batches(scene, tmp_path, monkeypatch):
    spec = spec_of(scene, batch=4)
    full = wa.sweep(scene, spec, tmp_path / "a", progress=False).table
    calls = []
    real = sw.Plan.run_batch

    def interrupted(self, rows, device=None, batch_size=None):
        calls.append(rows[0])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(self, rows, device, batch_size)
    monkeypatch.setattr(sw.Plan, "run_batch", interrupted)
    with pytest.raises(KeyboardInterrupt):  # one thread, so that "the second batch" is batch 1
        wa.sweep(scene, spec, tmp_path / "b", devices=["cpu"], progress=False)
    assert sorted(p.name for p in (tmp_path / "b" / "batches").iterdir()) == ["b000000.npz"]
    assert not (tmp_path / "b" / "outcomes.parquet").exists()
    monkeypatch.setattr(sw.Plan, "run_batch", real)
    res = wa.sweep(scene, spec, tmp_path / "b", progress=False)
    assert res.ran_batches == 2
    for k in full:
        np.testing.assert_array_equal(res.table[k], full[k])
    with pytest.raises(wa.SweepError, match="holds another sweep"):
        wa.sweep(scene, spec_of(scene, replicates=1), tmp_path / "b", progress=False)


def test_csv_when_pyarrow_is_missing(tmp_path, monkeypatch):
    import builtins
    real = builtins.__import__
    monkeypatch.setattr(builtins, "__import__", lambda name, *a, **k: (_ for _ in ()).throw(ImportError(name))
                        if name.startswith("pyarrow") else real(name, *a, **k))
    table = {"variant": np.arange(3), "status": np.array(["done", "failed", "done"]), "work": np.array([1.5, 2, 3])}
    path = sw.write_table(table, tmp_path / "t")
    assert path.suffix == ".csv"
    back = sw.read_table(path)
    np.testing.assert_array_equal(back["work"], table["work"])
    np.testing.assert_array_equal(back["status"], table["status"])


def test_memory_fit_is_measured_from_a_probe(scene):
    plan = sw.Plan(scene, spec_of(scene))
    assert sw.fit_batch(plan) == 12  # the whole sweep fits
    group, pushes = plan.batch(np.arange(64) % 12)
    from warpanim.run import simulate_group
    sim64 = simulate_group(plan.scene, group, pushes, outcomes=True)[0]
    group, pushes = plan.batch(np.arange(128) % 12)
    sim128 = simulate_group(plan.scene, group, pushes, outcomes=True)[0]
    per = (sim128.device_bytes() - sim64.device_bytes()) / 64
    assert 10_000 < per < 100_000  # bytes per humanoid instance: state, scratch, splines, slots


def test_cli_sweep(scene, tmp_path):
    out = tmp_path / "cli"
    r = subprocess.run([sys.executable, "-m", "warpanim.cli", "sweep", str(scene), "--param", "push.yaw=0:180:2",
                        "--replicates", "1", "--out", str(out), "--quiet"], capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "12 rows" in r.stdout and (out / "outcomes.parquet").is_file()
    r = subprocess.run([sys.executable, "-m", "warpanim.cli", "sweep", str(scene), "--param", "push.yaw"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2 and "must be KEY=SPEC" in r.stderr


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_matches_local_and_survives_a_killed_worker(scene, tmp_path, ray_cluster, monkeypatch):
    spec = spec_of(scene, batch=3)
    local = wa.sweep(scene, spec, tmp_path / "local", progress=False).table
    marker = tmp_path / "killed"
    monkeypatch.setenv("WARPANIM_SWEEP_FAULT", f"1:{marker}")  # the worker that starts batch 1 dies
    res = wa.sweep(scene, spec, tmp_path / "ray", backend="ray", progress=False)
    assert marker.exists()  # a worker did die mid-sweep
    assert res.ran_batches == 4 and len(list((tmp_path / "ray" / "batches").iterdir())) == 4
    for k in local:
        np.testing.assert_array_equal(res.table[k], local[k])  # every row once, bit for bit


def test_several_devices_give_the_same_table(scene, tmp_path):
    """The multi-device path (one thread per device entry; here the CPU device twice, as on a
    host with two GPUs) gathers the rows in order, bit for bit as on one device."""
    spec = spec_of(scene, batch=2)
    one = wa.sweep(scene, spec, tmp_path / "one", devices=["cpu"], progress=False).table
    two = wa.sweep(scene, spec, tmp_path / "two", devices=["cpu", "cpu"], progress=False).table
    for k in one:
        np.testing.assert_array_equal(two[k], one[k])


def test_every_kind_of_key_lands_where_it_should(scene):
    """Each swept key reaches the simulation: movement parameters, variation and each push field."""
    spec = wa.parse_sweep({"method": "random", "samples": 5, "seed": 2, "params": {
        "params.hold": {"range": [0.1, 0.3]}, "variation.body_scale": {"range": [0.9, 1.1]},
        "variation.strength_scale": {"range": [0.5, 2.0], "log": True}, "push.force": {"range": [10, 90]},
        "push.yaw": {"range": [0, 360]}, "push.at": {"range": [0.1, 0.3]}, "push.duration": {"range": [0.05, 0.2]}}},
        "sweep")
    plan = sw.Plan(scene, spec)
    rows = np.array([4, 1, 3])
    d = plan.design
    group, (push,) = plan.batch(rows)
    np.testing.assert_array_equal(group.params["hold"], d["params.hold"][rows])
    np.testing.assert_array_equal(group.variation["body_scale"], d["variation.body_scale"][rows])
    np.testing.assert_array_equal(group.variation["strength_scale"], d["variation.strength_scale"][rows])
    np.testing.assert_allclose(np.linalg.norm(push.force, axis=1), d["push.force"][rows])
    yaw = np.radians(d["push.yaw"][rows])
    np.testing.assert_allclose(push.force[:, :2] / d["push.force"][rows, None], np.stack([np.cos(yaw), np.sin(yaw)], 1),
                               atol=1e-12)
    np.testing.assert_array_equal(push.at, d["push.at"][rows])
    np.testing.assert_array_equal(push.duration, d["push.duration"][rows])
    assert group.count == 3 and np.all(group.offsets == group.offsets[0])
    s = d["variation.strength_scale"]
    assert s.min() >= 0.5 and s.max() <= 2.0
