"""Movements, conditions and the scheduler.

References: the condition itself evaluated in numpy on a trajectory recorded step by step
without the scheduler, key and sync times computed by hand, and runs of one instance at a
time against the batch.
"""

import numpy as np
import pytest

import warpanim as wa
from warpanim.expr import Expr, ExprError
from warpanim.scheduler import DONE, FAILED
from warpanim.splines import clamped_cubic, evaluate

ARM = """<mujoco><worldbody><body name="arm" pos="0 0 1"><joint name="shoulder" axis="0 1 0" range="-150 150"
  damping="0.1"/><geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04" mass="2"/>
  <body name="fore" pos="0.5 0 0"><joint name="elbow" axis="0 1 0" range="-150 150" damping="0.1"/>
  <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="1"/></body></body></worldbody>
  <actuator><motor joint="shoulder" ctrlrange="-200 200"/><motor joint="elbow" ctrlrange="-100 100"/></actuator>
</mujoco>"""
DT = 1e-3


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    p = tmp_path_factory.mktemp("arm") / "arm.xml"
    p.write_text(ARM)
    return wa.load_character(p)


class Swing(wa.ElementaryMovement):
    """A DOF to ``angle`` in ``time`` s, one key; final: time is up (the default)."""

    params = (wa.Param("angle", "float", (-2.0, 2.0), 1.0, "rad"), wa.Param("time", "float", (0.05, 5.0), 0.5, "s"))

    def __init__(self, name="swing", dof="shoulder", final=None, initial=None, intermediate=None):
        self.name, self.dofs = name, (dof,)
        self.final, self.initial, self.intermediate = final, initial, intermediate

    def duration(self, params):
        return params["time"]

    def keys(self, t, state, params):
        return {self.dofs[0]: (params["time"][:, None], params["angle"][:, None])}


def _sim(ch, n, device):
    return wa.Simulation(ch, n, dt=DT, device=device)


def _reference(ch, n, device, angle, time, steps):
    """q of the shoulder after every step, the same keys set by hand, no scheduler; and the ideal."""
    sim = _sim(ch, n, device)
    sim.set_keys("shoulder", np.full((n, 1), time), np.full((n, 1), angle))
    q = []
    for _ in range(steps):
        sim.step(1)
        q.append(sim.q[:, 0].astype(float))
    coef = clamped_cubic(np.array([[0.0, time]] * n), np.array([[0.0, angle]] * n), np.zeros(n))
    ideal = np.array([evaluate(coef, np.zeros((n, 1)), min((k + 1) * DT, time))[:, 0] if (k + 1) * DT < time
                      else np.full(n, angle) for k in range(steps)])
    return np.array(q), ideal


def _end_step(sched, i=0, node=0, kind="end"):
    e = sched.events
    e = e[(e["instance"] == i) & (e["node"] == node) & (e["kind"] == wa.scheduler.EVENT_KINDS.index(kind))]
    return int(e["step"][0]) if len(e) else None


# ----------------------------------------------------------------------------- parameters


def test_param_types_domains_and_errors():
    p = wa.Param("depth", "float", (0.0, 0.5), 0.2, "m")
    np.testing.assert_array_equal(p.resolve(None, 3), [0.2, 0.2, 0.2])
    np.testing.assert_array_equal(p.resolve([0.1, 0.2, 0.3], 3), [0.1, 0.2, 0.3])
    with pytest.raises(wa.ParamError, match=r"'depth' \(float, \[0, 0.5\]\): value 0.7 is outside the domain"):
        p.resolve(0.7, 3)
    with pytest.raises(wa.ParamError, match="one value or 3"):
        p.resolve([0.1, 0.2], 3)
    with pytest.raises(wa.ParamError, match="not a number"):
        p.resolve("deep", 1)
    assert wa.Param("n", "int", (1, 5), 2).resolve(3.0, 2).dtype.kind == "i"
    with pytest.raises(wa.ParamError, match="not an integer"):
        wa.Param("n", "int", (1, 5), 2).resolve(2.5, 1)
    with pytest.raises(wa.ParamError, match="not a bool"):
        wa.Param("fast", "bool", None, False).resolve(1, 1)
    style = wa.Param("style", "choice", ("calm", "wild"), "calm")
    assert list(style.resolve(["wild", "calm"], 2)) == ["wild", "calm"]
    with pytest.raises(wa.ParamError, match=r"one of 'calm', 'wild'.*'mad' is not among the options"):
        style.resolve("mad", 1)
    v = wa.Param("target", "vector", ((-1, 1), (-1, 1), (0, 2)), (0, 0, 1))
    assert v.resolve(None, 4).shape == (4, 3)
    with pytest.raises(wa.ParamError, match="3 components"):
        v.resolve((0, 0), 1)
    with pytest.raises(wa.ParamError, match="needs a default"):
        wa.Param("x", "float", (0, 1))
    with pytest.raises(wa.ParamError, match="outside the domain"):
        wa.Param("x", "float", (0, 1), 2.0)


def test_unknown_parameter_is_named(arm, device):
    with pytest.raises(wa.ParamError, match="movement 'swing': unknown parameter 'angel'; did you mean 'angle'"):
        wa.Scheduler(_sim(arm, 1, device), Swing(), params={"angel": 0.3})
    with pytest.raises(wa.ParamError, match=r"movement 'swing': parameter 'angle'.*value 3.0 is outside"):
        wa.Scheduler(_sim(arm, 1, device), Swing(), params={"angle": 3.0})


def test_expressions_are_safe_and_vectorised():
    e = Expr("min(a, 0.4) * 2 + (1 if fast else 0)")
    np.testing.assert_allclose(e({"a": np.array([0.1, 0.9]), "fast": np.array([True, False])}), [1.2, 0.8])
    assert Expr("radians(180)").constant() == pytest.approx(np.pi)
    assert Expr("t[1] * 2")({"t": np.array([[1.0, 2.0]])})[0] == 4.0
    for bad in ("__import__('os')", "a.b", "(lambda: 1)()", "open('x')", "[1, 2]", "a[b]"):
        with pytest.raises(ExprError):
            Expr(bad)
    with pytest.raises(ExprError, match="unknown name 'b'"):
        Expr("a + b")({"a": 1.0})


# ----------------------------------------------------------------------------- conditions


@pytest.mark.parametrize("condition, holds", [
    (wa.Coordinate("shoulder", near=0.6, within=0.01), lambda q, ideal, k: abs(q - 0.6) <= 0.01),
    (wa.Coordinate("shoulder", near="angle * 0.6", within=0.002, relative=True),  # 0.2 % of the 300 degree range
     lambda q, ideal, k: abs(q - 0.6) <= 0.002 * np.radians(300)),
    # the strong arm lags its ideal by at most 1.7 mrad: the first step it lags by more than 1 mrad
    (wa.Not(wa.Coordinate("shoulder", near="ideal", within=0.001)), lambda q, ideal, k: abs(q - ideal) > 0.001),
    (wa.Not(wa.Coordinate("shoulder", near="ideal", within=0.0002, relative=True)),
     lambda q, ideal, k: abs(q - ideal) > 0.0002 * np.radians(300)),
    (wa.Elapsed(at_least=0.123), lambda q, ideal, k: k >= 123),
    (wa.Elapsed(at_least=0.5, relative=True), lambda q, ideal, k: k >= 250),  # half the 0.5 s duration
    (wa.All(wa.Elapsed(at_least=0.1), wa.Coordinate("shoulder", near=0.6, within=0.05)),
     lambda q, ideal, k: k >= 100 and abs(q - 0.6) <= 0.05),
    (wa.Any(wa.Elapsed(at_least=0.45), wa.Coordinate("shoulder", near=0.3, within=0.01)),
     lambda q, ideal, k: k >= 450 or abs(q - 0.3) <= 0.01),
    (wa.Not(wa.Coordinate("shoulder", near=0.0, within=0.2)), lambda q, ideal, k: abs(q) > 0.2),
])
def test_final_condition_holds_at_the_step_the_reference_says(arm, device, condition, holds):
    steps = 600
    q, ideal = _reference(arm, 1, device, 1.0, 0.5, steps)
    expect = next(k + 1 for k in range(steps) if holds(q[k, 0], ideal[k, 0], k + 1))
    sched = wa.Scheduler(_sim(arm, 1, device), Swing(final=condition)).run(duration=steps * DT)
    assert 1 < expect < steps and _end_step(sched) == expect
    assert sched.status[0] == DONE


def test_intermediate_condition_stops_the_instance_where_it_fails(arm, device):
    q, _ = _reference(arm, 1, device, 1.0, 0.5, 600)
    expect = next(k + 1 for k in range(600) if abs(q[k, 0]) > 0.3)
    sim = _sim(arm, 1, device)
    sched = wa.Scheduler(sim, Swing(intermediate=wa.Coordinate("shoulder", near=0.0, within=0.3))).run()
    assert sched.status[0] == FAILED and sim.status[0] == 2
    assert _end_step(sched, kind="fail") == expect
    frozen = sim.q.copy()
    sim.step(50)
    np.testing.assert_array_equal(sim.q, frozen)  # stopped where it failed
    assert "intermediate condition 'shoulder' within 0.3 of 0 failed at t = " in sched.why(0)
    assert any("fail" in line for line in sched.log(0))


def test_initial_condition_is_checked_at_the_start(arm, device):
    sim = _sim(arm, 2, device)
    q = sim.q.copy()
    q[1, 0] = 1.0
    sim.set_state(q, np.zeros((2, arm.nv)))
    sched = wa.Scheduler(sim, Swing(initial=wa.Coordinate("shoulder", near=1.0, within=0.1))).run()
    assert list(sched.status) == [FAILED, DONE]
    assert _end_step(sched, 0, kind="fail") == 0 and "initial condition" in sched.why(0)
    assert abs(sim.q[0, 0]) < 1e-6  # it never moved


@pytest.fixture(scope="module")
def humanoid_ch():
    return wa.load_character("humanoid")


@pytest.mark.parametrize("condition, ends", [
    (wa.Support("feet"), True), (wa.Support("left_foot", present=False), False),
    (wa.Support("body", present=False), True), (wa.Support("body"), False),
    (wa.Support("foot_l/heel_l/[0-3]", all=True), True),  # the heel's sole corners
    (wa.Support("foot_l/heel_l/*", all=True), False),  # its top corners are in the air
    (wa.Support("feet", present=False, all=True), True),  # not every point of the feet touches
])
def test_support_conditions_on_a_standing_humanoid(humanoid_ch, device, condition, ends):
    hold = Swing("hold", dof="neck_flex", final=wa.Any(condition, wa.Elapsed(at_least=0.2)))
    sim = _sim(humanoid_ch, 1, device)
    sim.step(20)  # settle on the ground
    sched = wa.Scheduler(sim, hold, params={"angle": 0.0, "time": 0.1}).run()
    assert (_end_step(sched) - 20 == 1) == ends  # the condition holds right away, or the time-out ends it


def test_support_group_errors(humanoid_ch):
    with pytest.raises(KeyError, match="support group 'left_fot' names no support point"):
        humanoid_ch.support_group("left_fot")
    assert len(humanoid_ch.support_group("left_foot")) == 16


# --------------------------------------------------------------------------- the scheduler


def test_latches_are_not_missed_between_ticks(arm, device):
    final = wa.Coordinate("shoulder", near=0.6, within=0.01)
    every = wa.Scheduler(_sim(arm, 1, device), Swing(final=final), tick=DT).run(duration=0.6)
    coarse = wa.Scheduler(_sim(arm, 1, device), Swing(final=final), tick=0.05).run(duration=0.6)
    assert _end_step(every) == _end_step(coarse) and _end_step(every) % 50 != 0


def test_start_start_and_start_end_timing_to_the_step(arm, device):
    a, b, c = Swing("a"), Swing("b", dof="elbow"), Swing("c", dof="elbow")
    plan = wa.CompoundMovement("sync", [[a], [b, c]], sync=[wa.StartStart("a", "b", delay=0.123),
                                                            wa.StartEnd("a", "c", gap=0.05)])
    for tick in (DT, 0.02):
        sched = wa.Scheduler(_sim(arm, 1, device), plan, params={"b.time": 0.2}, tick=tick).run()
        assert _end_step(sched, node=1, kind="start") == 123
        assert _end_step(sched, node=0) == 500  # a's default duration
        assert _end_step(sched, node=2, kind="start") == 550  # after b ended (323) and 50 ms after a ended
        assert sched.status[0] == DONE


def test_sequence_follows_the_end_and_nesting(arm, device):
    inner = wa.CompoundMovement("inner", [[Swing("out"), wa.Part(Swing("back"), params={"angle": -0.5}, gap=0.1)]])
    outer = wa.CompoundMovement("outer", [[wa.Part(inner, "first"), wa.Part(inner, "second")]])
    assert [n.path for n in outer.nodes] == ["first/out", "first/back", "second/out", "second/back"]
    assert "first.out.angle" in outer.param_dict and "first.back.angle" not in outer.param_dict
    sim = _sim(arm, 1, device)
    sched = wa.Scheduler(sim, outer, params={"second.out.time": 0.3}).run()
    starts = [_end_step(sched, node=k, kind="start") for k in range(4)]
    assert starts == [0, 600, 1100, 1500]  # 0.5 s, gap 0.1, 0.5 s, 0.3 s, gap 0.1
    assert sched.status[0] == DONE and abs(sim.q[0, 0] + 0.5) < 0.01


def test_parameter_merging_grouping_and_defaults(arm):
    a, b = Swing("a"), Swing("b", dof="elbow")
    c = wa.CompoundMovement("c", [[a], [b]], merge={"time": ["a.time", "b.time"]}, defaults={"time": 0.7})
    assert set(c.param_dict) == {"time", "a.angle", "b.angle"} and c.param_dict["time"].default == 0.7
    renamed = wa.CompoundMovement("r", [[a]], merge={"t": ["a.time"]})  # one name: a new name for it
    assert set(renamed.param_dict) == {"t", "a.angle"}
    with pytest.raises(wa.ParamError, match="merge 't' needs a list of parameters"):
        wa.CompoundMovement("bad", [[a]], merge={"t": []})
    g = wa.CompoundMovement("g", [[a], [b]], group={"arms": ["a", "b"]})
    assert set(g.param_dict) == {"arms.angle", "arms.time"}
    values = g.node_params({k: p.resolve(0.3, 2) for k, p in g.param_dict.items()}, 2)
    assert all(np.all(v["angle"] == 0.3) for v in values)

    class Count(Swing):
        params = (wa.Param("angle", "int", (0, 3), 1),)
    with pytest.raises(wa.ParamError, match=r"joins 'a.angle' \(float\) and 'n.angle' \(int\)"):
        wa.CompoundMovement("bad", [[a], [Count("n", dof="elbow")]], merge={"angle": ["a.angle", "n.angle"]})
    with pytest.raises(wa.ParamError, match="unknown parameter 'a.speed'"):
        wa.CompoundMovement("bad", [[a], [b]], merge={"x": ["a.speed", "b.time"]})
    narrow = Swing("z", dof="elbow")
    narrow.params = (wa.Param("angle", "float", (1.5, 2.0), 1.8), Swing.params[1])
    m = wa.CompoundMovement("m", [[a], [narrow]], merge={"angle": ["a.angle", "z.angle"]})
    assert m.param_dict["angle"].domain == (1.5, 2.0) and m.param_dict["angle"].default == 1.8
    apart = Swing("y", dof="elbow")
    apart.params = (wa.Param("angle", "float", (2.5, 3.0), 2.8), Swing.params[1])
    with pytest.raises(wa.ParamError, match="do not overlap"):
        wa.CompoundMovement("bad", [[a], [apart]], merge={"angle": ["a.angle", "y.angle"]})


def test_dof_conflicts_and_incompatible_sequences_are_refused(arm):
    with pytest.raises(wa.MovementError, match="parts 'a' and 'b' both drive DOF 'shoulder'"):
        wa.CompoundMovement("c", [[Swing("a")], [Swing("b")]])
    # ordered by a start-end sync: no conflict
    wa.CompoundMovement("c", [[Swing("a")], [Swing("b")]], sync=[wa.StartEnd("a", "b")])
    up = Swing("up", final=wa.All(wa.Elapsed(at_least=1, relative=True), wa.Coordinate("shoulder", 1.0, 0.05)))
    down = Swing("down", initial=wa.Coordinate("shoulder", near=0.0, within=0.1))
    with pytest.raises(wa.MovementError, match="'up' cannot be followed by 'down'.*within 0.05 of 1.*within 0.1 of 0"):
        wa.CompoundMovement("c", [[up, down]])
    lift = Swing("lift", final=wa.Support("left_foot", present=False))
    land = Swing("land", dof="elbow", initial=wa.Support("left_foot"))
    with pytest.raises(wa.MovementError, match="'lift' cannot be followed by 'land'"):
        wa.CompoundMovement("c", [[lift, land]])
    wa.CompoundMovement("c", [[lift, wa.Part(land, gap=0.2)]])  # with a gap, anything may happen in between


def test_failure_of_one_instance_leaves_the_others_untouched(arm, device):
    guard = wa.Coordinate("shoulder", near=0.0, within=1.0)
    plan = wa.CompoundMovement("p", [[Swing("out", intermediate=guard), wa.Part(Swing("back"), params={"angle": 0.0})]])
    angles = np.array([0.5, 1.6, 0.7, 0.9])  # instance 1 swings past the guard
    runs = []
    for a in (angles, np.where(np.arange(4) == 1, 0.6, angles)):
        sim = _sim(arm, 4, device)
        sched = wa.Scheduler(sim, plan, params={"out.angle": a}).run()
        runs.append((sim.q.copy(), sched.status.copy()))
    assert list(runs[0][1]) == [DONE, FAILED, DONE, DONE] and list(runs[1][1]) == [DONE] * 4
    np.testing.assert_array_equal(runs[0][0][[0, 2, 3]], runs[1][0][[0, 2, 3]])


def test_a_broken_instance_is_reported_and_the_others_finish(arm, device):
    sim = _sim(arm, 3, device)
    qd = np.zeros((3, arm.nv))
    qd[1, 0] = np.nan
    sim.set_state(sim.q, qd)
    sched = wa.Scheduler(sim, Swing()).run()
    assert list(sched.status) == [DONE, wa.scheduler.BROKEN, DONE]
    assert "non-finite or runaway state" in sched.why(1) and sched.why(0) == ""


def test_scheduler_is_deterministic(arm, device):
    def run():
        sim = _sim(arm, 8, device)
        s = wa.Scheduler(sim, Swing(final=wa.Coordinate("shoulder", near="angle", within=0.02)),
                         params={"angle": np.linspace(-1, 1, 8)}, tick=0.01).run(duration=1.0)
        return sim.q, s.events
    (q1, e1), (q2, e2) = run(), run()
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(e1, e2)


def test_feedback_movements_rerun_their_keys_every_tick(arm, device):
    calls = []

    class Track(Swing):
        feedback = True

        def keys(self, t, state, params):
            calls.append(t.copy())
            return {"shoulder": ([0.2], np.full((len(t), 1), 0.5))}
    wa.Scheduler(_sim(arm, 2, device), Track("track"), tick=0.1).run()
    steps = [round(c[0] / 0.1) for c in calls]
    assert steps == [0, 1, 2, 3, 4] and all(len(c) == 2 for c in calls)


def test_default_tick_is_every_step_then_10_ms_with_feedback_and_20_ms_without(arm, device):
    """Up to 256 instances the scheduler ticks every step; above, every 10 ms when a part of the
    movement is a feedback movement (the tick the library's balance is made and measured at),
    else every 20 ms; a tick given is kept."""
    class Track(Swing):
        feedback = True

    keyed, fed = Swing("keyed"), wa.CompoundMovement("fed", [[Swing("keyed"), Track("track")]])
    assert wa.Scheduler(_sim(arm, 256, device), fed).tick_steps == 1
    assert wa.Scheduler(_sim(arm, 257, device), fed).tick_steps == 10
    assert wa.Scheduler(_sim(arm, 257, device), keyed).tick_steps == 20
    assert wa.Scheduler(_sim(arm, 257, device), fed, tick=0.02).tick_steps == 20


def test_keys_for_undeclared_dof_is_an_error(arm, device):
    class Rogue(Swing):
        def keys(self, t, state, params):
            return {"elbow": ([0.1], np.zeros((len(t), 1)))}
    with pytest.raises(wa.MovementError, match="keys for 'elbow', which is not among its DOFs"):
        wa.Scheduler(_sim(arm, 1, device), Rogue()).run()


def test_batch_of_1024_variants_matches_one_at_a_time(arm, device):
    plan = wa.CompoundMovement("out_and_back", [[
        Swing("out", final=wa.All(wa.Elapsed(at_least=1, relative=True), wa.Coordinate("shoulder", "angle", 0.05))),
        wa.Part(Swing("back", dof="elbow"), params={"time": 0.2})]])
    rng = np.random.default_rng(7)
    params = {"out.angle": rng.uniform(-1.5, 1.5, 1024), "out.time": rng.uniform(0.2, 0.4, 1024),
              "back.angle": rng.uniform(-1, 1, 1024)}
    sim = _sim(arm, 1024, device)
    batch = wa.Scheduler(sim, plan, params=params, tick=0.02).run(duration=0.8)
    assert (batch.status == DONE).mean() > 0.9
    for i in range(1024):
        one = _sim(arm, 1, device)
        s = wa.Scheduler(one, plan, params={k: v[i:i + 1] for k, v in params.items()}, tick=0.02).run(duration=0.8)
        assert s.status[0] == batch.status[i]
        np.testing.assert_array_equal(one.q[0], sim.q[i])
        e, eb = s.events, batch.events
        np.testing.assert_array_equal(e["step"], eb[eb["instance"] == i]["step"])


# ---------------------------------------------------------------------------------- TOML

SWING_TOML = """name = "swing"
doc = "The shoulder out to an angle and the elbow bent by an offset."
duration = "time"

[params.angle]
type = "float"
domain = [-2.0, 2.0]
default = 1.0
unit = "rad"

[params.time]
type = "float"
domain = [0.1, 5.0]
default = 0.5
unit = "s"

[[keys]]
dof = "shoulder"
times = ["time / 2", "time"]
values = ["angle / 2", "angle"]

[[keys]]
dof = "elbow"
times = ["time"]
offsets = [0.3]

[conditions]
final = { all = [{ elapsed = [1.0, inf], relative = true }, { coordinate = "shoulder", near = "angle", within = 0.05 }] }
"""


def test_toml_movement_keys_offsets_and_conditions(arm, device, tmp_path):
    path = tmp_path / "swing.toml"
    path.write_text(SWING_TOML)
    m = wa.load_movement(path)
    assert m.name == "swing" and m.dofs == ("shoulder", "elbow") and m.param_dict["angle"].unit == "rad"
    sim = _sim(arm, 2, device)
    q = sim.q.copy()
    q[:, 1] = [0.0, 0.4]
    sim.set_state(q, np.zeros((2, arm.nv)))
    sched = wa.Scheduler(sim, m, params={"angle": [0.5, -0.8], "time": 0.4}).run()
    assert list(sched.status) == [DONE, DONE]
    assert _end_step(sched, 0) >= 400 and _end_step(sched, 1) >= 400
    np.testing.assert_allclose(sim.q[:, 0], [0.5, -0.8], atol=0.05)
    np.testing.assert_allclose(sim.q[:, 1], [0.3, 0.7], atol=0.02)  # offsets from where each elbow began


def test_toml_compound_with_tracks_sync_and_merge(arm, device, tmp_path):
    (tmp_path / "swing.toml").write_text(SWING_TOML.replace('[[keys]]\ndof = "elbow"\ntimes = ["time"]\n'
                                                            'offsets = [0.3]\n', ""))
    (tmp_path / "bend.toml").write_text('duration = 0.3\n[[keys]]\ndof = "elbow"\ntimes = [0.3]\nvalues = [1.0]\n')
    (tmp_path / "greet.toml").write_text("""name = "greet"
[[track]]
parts = ["swing", { movement = "swing", label = "back", params = { angle = 0.0 }, gap = 0.1 }]
[[track]]
parts = ["bend"]
[[sync]]
kind = "start-start"
a = "swing"
b = "bend"
delay = 0.2
[merge]
time = ["swing.time", "back.time"]
""")
    g = wa.load_movement(tmp_path / "greet.toml")
    assert set(g.param_dict) == {"swing.angle", "time"}
    sched = wa.Scheduler(_sim(arm, 1, device), g, params={"time": 0.3}).run()
    assert [_end_step(sched, node=k, kind="start") for k in range(3)] == [0, 400, 200]
    assert sched.status[0] == DONE


@pytest.mark.parametrize("text, match", [
    ('[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = [1.0]\nspeed = 2\n', r":5: keys\[0\]: unknown key 'speed'"),
    ('[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = ["angel"]\n', r":4: keys\[0\]: unknown name 'angel'"),
    ('[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = ["__import__(1)"]\n', r"keys\[0\]: .*is not allowed"),
    ('[[keys]]\ndof = "shoulder"\ntimes = [0.5]\n', "give exactly one of values"),
    ('[params.x]\ntype = "float"\ndomain = [0, 1]\ndefault = 3\n[[keys]]\ndof = "shoulder"\ntimes = [1]\nvalues = [0]\n',
     r":1: parameter 'x' .*the default 3 is outside the domain"),
    ('[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = [1.0]\n[conditions]\nfinal = { support = "x", near = 1 }\n',
     r"conditions.final: unknown key 'near' in a support condition"),
    ('[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = [1.0]\n[conditions]\nlast = { elapsed = [0, 1] }\n',
     r":6: \[conditions\]: unknown key 'last'"),
    ('name = "x"\n', "needs \\[\\[keys\\]\\]"),
    ('limp = "shoulder"\n', "limp must be a list of DOF names"),
    ('limp = ["shoulder"]\n[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = [1.0]\n', "'shoulder' is both keyed and limp"),
    ('swing = "left_foot"\n[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = [1.0]\n',
     "swing must be a list of support group names"),
    ('[[keys]\n', "not valid TOML"),
])
def test_toml_errors_name_file_line_and_fix(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(wa.MovementError, match=match) as e:
        wa.load_movement(p)
    assert str(p) in str(e.value)


def test_toml_errors_found_when_run(arm, device, tmp_path):
    p = tmp_path / "m.toml"
    p.write_text('[[keys]]\ndof = "wrist"\ntimes = [0.5]\nvalues = [1.0]\n')
    with pytest.raises(wa.MovementError, match=f"{p}: movement 'm': character 'arm' has no DOF 'wrist'"):
        wa.Scheduler(_sim(arm, 1, device), wa.load_movement(p))
    p.write_text('[params.t]\ndomain = [-1, 1]\ndefault = 0.5\n[[keys]]\ndof = "shoulder"\ntimes = ["t"]\nvalues = [1]\n')
    with pytest.raises(wa.MovementError, match=r"times must be > 0 and increasing.*instance row 0"):
        wa.Scheduler(_sim(arm, 1, device), wa.load_movement(p), params={"t": -0.5}).run()
    p.write_text('swing = ["foot"]\n[[keys]]\ndof = "shoulder"\ntimes = [0.5]\nvalues = [1.0]\n')
    with pytest.raises(wa.MovementError, match=f"{p}: movement 'm': swing: character 'arm': support group 'foot' "
                                               "names no support point"):
        wa.Scheduler(_sim(arm, 1, device), wa.load_movement(p))


def test_a_movement_states_character_is_each_rows_variant_kept_while_the_rows_stay(arm):
    """MovementState.character: variant k of the crowd for the row of instance k, in row order;
    the same object (and so its uploaded model) from tick to tick while the rows are the same,
    a new one when they change."""
    ch = arm.with_variants(body_scale=[0.9, 1.0, 1.1])
    memo, q, qd = {}, np.zeros((2, ch.nq)), np.zeros((2, ch.nv))
    state = lambda rows: wa.MovementState(ch, q, qd, None, np.zeros(2), np.array(rows), memo)  # noqa: E731
    first = state([2, 0]).character
    np.testing.assert_allclose(first.body_scale, [1.1, 0.9])
    assert state([2, 0]).character is first
    other = state([0, 1]).character
    assert other is not first
    np.testing.assert_allclose(other.body_scale, [0.9, 1.0])
    assert wa.MovementState(arm, q, qd, None, np.zeros(2), np.array([1, 0])).character is arm  # one variant: itself


def test_a_movement_state_keeps_values_on_the_device_by_instance_and_reads_the_state_there(arm, device):
    """MovementState.on_device(name, ...): a Warp array [size, ...] on the state's device, made
    with zeros, the same array from tick to tick, grown for a crowd with more instances keeping
    its rows; keep and kept write and read it at the state's rows. of_simulation: q, qd, support
    and time gathered on the simulation's device, the same as rows_state reads; on_device() is
    q, then qd there."""
    import warp as wp
    sim = _sim(arm, 5, device)
    q = np.tile(np.linspace(0.1, 0.5, 5)[:, None], (1, arm.nq))
    sim.set_state(q, np.full((5, arm.nv), 0.3))
    memo = {}
    state = wa.MovementState.of_simulation(sim, np.array([3, 1]), memo)
    assert state.size == 5 and state._host is None  # nothing read to the host yet
    gathered = state.on_device().numpy()
    np.testing.assert_allclose(gathered[:, :arm.nq], q[[3, 1]], rtol=1e-6)
    np.testing.assert_allclose(gathered[:, arm.nq:arm.nq + arm.nv], 0.3, rtol=1e-6)
    for got, want in zip((state.q, state.qd, state.support, state.time), sim.rows_state(np.array([3, 1]))):
        np.testing.assert_array_equal(got, want)
    store = state.on_device("clock")
    assert store.shape == (5,) and str(store.device) == str(wp.get_device(device))
    np.testing.assert_array_equal(store.numpy(), 0.0)
    state.keep("clock", [1.5, 2.5])
    assert state.on_device("clock") is store
    np.testing.assert_array_equal(store.numpy(), [0, 2.5, 0, 1.5, 0])
    np.testing.assert_array_equal(state.kept("clock"), [1.5, 2.5])
    held = state.on_device("held", (2, 3), int)
    assert held.shape == (5, 2, 3) and held.dtype == wp.int32
    bigger = wa.MovementState(arm, q[:2], q[:2, :arm.nv], None, np.zeros(2), np.array([6, 3]), memo, device, 8)
    grown = bigger.on_device("clock")
    assert grown.shape == (8,)
    np.testing.assert_array_equal(bigger.kept("clock"), [0.0, 1.5])  # row 3 kept, row 6 new
