"""The motion library (motions/): its movements, `warpanim motions`, transition synthesis."""

import pathlib

import numpy as np
import pytest
import warp as wp

import warpanim as wa
from warpanim.kernels import walk as walk_kernels
from warpanim.cli import main as cli
from warpanim.compound import CompoundMovement
from warpanim.motions import library
from warpanim.movement import ElementaryMovement, MovementState
from warpanim.scheduler import EVENT_KINDS
from warpanim.splines import values_at
from warpanim.transitions import TransitionError, find_transition

OVERSHOOT = 0.2  # rad: the most an ideal trajectory may pass its keys by (C2 splines bulge near holds)
ISSUE_LIST = ["stand", "walk", "weight_shift", "squat", "jump", "step_left", "step_right", "walk_start", "walk_cycle",
              "walk_stop", "turn", "wave", "reach", "point", "bow", "look_around", "sit_down", "stand_up",
              "collapse"]


@pytest.fixture(scope="module")
def ch():
    return wa.load_character("humanoid")


@pytest.fixture(scope="module")
def lib():
    return library()


def test_the_library_holds_the_movements_it_promises(lib):
    elementary = [n for n, m in lib.items() if isinstance(m, ElementaryMovement)]
    assert set(ISSUE_LIST) <= set(elementary) and len(elementary) >= 15
    assert set(lib["go_limp"].limp) == set(lib["go_limp"].dofs) and len(lib["go_limp"].limp) == 30  # all joints
    for name in ("walk_steps", "walk_and_wave", "jump_twice", "sit_stand_walk", "greet"):
        assert isinstance(lib[name], CompoundMovement)
    for m in lib.values():
        assert m.doc, m.name
        for p in m.params:
            assert p.doc and p.default is not None, (m.name, p.name)
            p.check(p.default, f"{m.name}.{p.name}")


@pytest.mark.parametrize("name", ISSUE_LIST)
def test_ideal_trajectories_at_the_defaults_stay_near_their_keys_and_in_range(lib, ch, name):
    """From the rest pose, every DOF's spline through the movement's keys at its defaults stays
    within the joint's range and passes its keys' extremes by at most OVERSHOOT."""
    m = lib[name]
    m.check(ch)
    n = 2
    q = np.repeat(ch.rest_pose(), n, 0)
    state = MovementState(ch, q, np.zeros((n, ch.nv)), np.ones((n, len(ch.support_point_names)), bool), np.zeros(n))
    params = {p.name: np.full(n, p.default, float) for p in m.params}
    assert np.all(m.duration(params) > 0)
    keys = m.keys(np.zeros(n), state, params)
    assert keys and set(keys) <= set(m.dofs)
    for dof, (times, values) in keys.items():
        times, values = np.broadcast_to(times, np.shape(values)), np.asarray(values, float)
        lo, hi = ch.dof_range[ch.dof_index(dof)]
        assert np.all(np.isfinite(values)) and np.all(np.diff(times, axis=-1) > 0) and np.all(times > 0), dof
        p0 = q[0, ch.qpos_column(dof)]
        for i in range(n):
            ideal = values_at(np.linspace(0, times[i, -1], 500), p0, 0.0, times[i], values[i])
            top, bottom = max(values[i].max(), p0), min(values[i].min(), p0)
            assert ideal.max() <= min(top + OVERSHOOT, hi + 1e-6) and ideal.min() >= max(bottom - OVERSHOOT, lo - 1e-6), \
                (dof, ideal.min(), ideal.max(), values[i], lo, hi)


def test_motions_list_and_show(lib, capsys):
    assert cli(["motions", "list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in lib)
    assert cli(["motions", "show", "sit_stand_walk"]) == 0
    out = capsys.readouterr().out
    assert "transition inserted between 'sit_down' and 'stand': stand_up" in out
    assert cli(["motions", "show", "walk_cycle"]) == 0
    out = capsys.readouterr().out
    assert "stride" in out and "nominal duration: 1.1 s" in out and "right_heel" in out


def test_transitions_are_the_shortest_connecting_sequence(lib, ch):
    assert find_transition(lib["sit_down"], lib["walk_start"], lib, ch) == ["stand_up"]
    assert find_transition(lib["sit_down"], lib["wave"], lib, ch) == ["stand_up"]  # a wave is done standing
    assert find_transition(lib["walk_cycle"], lib["walk_stop"], lib, ch) == []
    assert find_transition(lib["squat"], lib["sit_down"], lib, ch) == []
    # inserted into a compound, between the right parts only
    sit_walk = lib["sit_stand_walk"]
    assert [n.movement.name for n in sit_walk.nodes][:4] == ["sit_down", "stand_up", "stand", "walk"]
    assert sit_walk.transitions == [("sit_down", "stand", ["stand_up"])]


def test_a_missing_transition_is_a_clear_error(lib, ch, tmp_path):
    # lying on the ground meets stand_up's initial condition (the seat group touches)
    assert find_transition(lib["collapse"], lib["walk_start"], lib, ch) == ["stand_up"]
    small = {k: lib[k] for k in ("collapse", "walk_start", "wave", "squat")}
    with pytest.raises(TransitionError, match="from 'collapse' to 'walk_start': 'body' touches but 'body' does "
                                              "not touch; the library has collapse, squat, walk_start, wave"):
        find_transition(lib["collapse"], lib["walk_start"], small, ch)
    f = tmp_path / "fall_walk.toml"
    f.write_text('name = "fall_walk"\n[[track]]\nparts = ["collapse", "walk_start"]\n')
    with pytest.raises(wa.MovementError, match=r"fall_walk.toml: compound 'fall_walk', track 0: no sequence"):
        wa.load_movement(f, small, ch)


def test_library_movements_reach_their_keys_in_simulation(lib, ch, device):
    """Upper-body movements on standing humanoids: the DOFs get to the keyed values."""
    sim = wa.Simulation(ch, 2, device=device)
    sim.step(20)
    adr = ch.qpos_column
    sched = wa.Scheduler(sim, lib["wave"], params={"rise": 0.5, "period": 0.5, "swing": 0.5})
    sched.run(duration=0.6)  # the arm is up from 0.5 s on
    assert np.allclose(sim.q[:, adr("shoulder_abd_r")], 2.3, atol=0.1)
    elbow = []
    for _ in range(40):  # 0.6 ... 1.0 s: half a swing up to 0.6 + swing at 0.75 s and back to 0.6 at 1.0 s
        sched.run(duration=0.01)
        elbow.append(sim.q[:, adr("elbow_flex_r")].copy())
    assert np.allclose(np.max(elbow, 0), 1.1, atol=0.1) and np.all(np.min(elbow, 0) < 0.8)
    sched.run()
    assert np.all(sched.status == 1), sched.status  # done, both
    assert np.allclose(sim.q[:, adr("shoulder_abd_r")], 0.0, atol=0.1)


def test_docs_list_every_library_movement(lib):
    import pathlib
    text = (pathlib.Path(__file__).parents[1] / "docs" / "motions.md").read_text()
    assert [n for n in lib if f"| `{n}` |" not in text] == []


def test_point_aims_the_straight_arm_in_the_asked_direction(lib, ch):
    """The IK pose of `point` puts the palm 0.6 m from the shoulder along (azimuth, elevation)."""
    from warpanim.dynamics import forward_kinematics
    from warpanim.rotations import qrot
    m, n = lib["point"], 3
    q = np.repeat(ch.rest_pose(), n, 0)
    state = MovementState(ch, q, np.zeros((n, ch.nv)), np.ones((n, len(ch.support_point_names)), bool), np.zeros(n))
    az, el = np.array([0.0, 0.5, -0.8]), np.array([0.2, 0.6, -0.3])
    params = {"azimuth": az, "elevation": el, "time": np.full(n, 0.6), "hold": np.full(n, 1.0)}
    keys = m.keys(np.zeros(n), state, params)
    posed = q.copy()
    for dof, (_, values) in keys.items():
        posed[:, ch.qpos_column(dof)] = np.asarray(values)[:, 1]  # held pose
    x = forward_kinematics(ch, posed).astype(float)
    hand, shoulder = ch.body_names.index("hand_r"), ch.body_names.index("upper_arm_r")
    palm = x[:, hand, :3] + qrot(x[:, hand, 3:], [0.0, 0.0, -0.06])
    d = palm - x[:, shoulder, :3]
    want = 0.6 * np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)
    assert np.abs(d - want).max() < 0.005, (d, want)  # IK converges to 1 mm; the shoulder offset in point.toml is rounded


def test_the_feedback_movements_compute_the_kinematics_on_the_states_device(lib, ch, device, monkeypatch):
    """stand, jump and walk compute their state's kinematics on MovementState.device (the
    simulation's, which the Scheduler passes), not on Warp's default device."""
    import warpanim.motions.jump as jump_module
    import warpanim.motions.stand as stand_module
    import warpanim.motions.walk as walk_module
    seen = []
    for module, names in ((stand_module, ("body_motion_on_device",)),
                          (jump_module, ("body_motion_on_device",)),
                          (walk_module, ("body_motion_on_device",))):  # the walk's per-tick kinematics (not its planning)
        for name in names:
            def spy(*args, _f=getattr(module, name), _name=name, device=None, **kwargs):
                seen.append((_name, device))
                return _f(*args, device=device, **kwargs)
            monkeypatch.setattr(module, name, spy)
    from warpanim.dynamics import set_down
    n = 2
    q = set_down(ch, np.repeat(ch.rest_pose(), n, 0), 5e-4)
    for name, times in (("stand", [0.0]), ("jump", [0.0, 2.0]), ("walk", [0.0])):  # the jump at 2 s: landed
        m, memo = lib[name], {}
        for t in times:
            state = MovementState(ch, q, np.zeros((n, ch.nv)), np.ones((n, len(ch.support_point_names)), bool),
                                  np.full(n, t), memo=memo, device=device)
            m.keys(np.full(n, t), state, {p.name: np.full(n, p.default, float) for p in m.params})
    assert len(seen) == 4 and {name for name, _ in seen} == {"body_motion_on_device"}
    assert all(d == device for _, d in seen), seen


def test_standing_balanced_beside_a_gesture_keeps_the_humanoid_up(lib, ch, device):
    """A wave alone topples the humanoid whose legs hold the pose by keys (the arm's swing tips
    it); with stand on its own track, all stay upright through the wave. Both start standing on
    the ground (set_down, as in benchmarks/capability.py; CPU run, deterministic)."""
    from warpanim.dynamics import set_down
    up = {}
    for name in ("wave", "stand_and_wave"):
        sim = wa.Simulation(ch, 4, device=device)
        sim.set_state(np.repeat(set_down(ch, ch.rest_pose(), 5e-4), 4, 0), np.zeros((4, ch.nv)))
        wa.Scheduler(sim, lib[name]).run(duration=6.0)
        up[name] = int((sim.q[:, 2] > 0.75).sum())
    assert up == {"wave": 0, "stand_and_wave": 4}


def test_go_limp_drops_the_humanoid_until_keys_take_the_joints_back(lib, ch, device):
    """go_limp: every strain decays at the fall rate (12.5 / s: none left after 80 ms), the body
    drops to the ground like the strengthless rag doll, and the movement ends lying there; a
    movement that keys the DOFs afterwards drives them with the muscles again."""
    sim = wa.Simulation(ch, 2, device=device)
    sim.step(200)
    sched = wa.Scheduler(sim, lib["go_limp"], params={"time": 0.5})
    sched.run(duration=0.1)
    assert sim.strain.max() == 0.0
    sched.run(duration=3.0)
    assert np.all(sched.status == 1) and np.all(sim.q[:, 2] < 0.4)  # ended lying on the ground
    ends = sched.events[sched.events["kind"] == EVENT_KINDS.index("end")]
    assert len(ends) == 2 and np.all(ends["time"] >= 0.7)  # at least `time` after its start at 0.2 s
    k = ch.dof_index("elbow_flex_r")
    elbow = lambda: sim.q[:, ch.qpos_column(k)]  # noqa: E731
    fallen = elbow().copy()  # where the fall left it
    assert np.all(np.abs(fallen - 1.2) > 0.5)
    sim.set_keys("elbow_flex_r", [0.5], np.full((2, 1), 1.2))
    puller = np.where(fallen < 1.2, 0, 1)  # the flexor (0) or the extensor (1), toward the key
    strain = []
    for _ in range(16):
        sim.step(50)
        strain.append(sim.strain[np.arange(2), k, puller].copy())
    assert np.max(strain, 0).min() > 0.9  # the muscle toward the key pulls, at full strain,
    np.testing.assert_allclose(elbow(), 1.2, atol=0.01)  # and brings the elbow to it
    assert sim.strain[:, ch.dof_index("knee_flex_r")].max() == 0.0  # the others stay limp


def test_leg_ik_puts_the_ankle_where_asked_by_mujocos_kinematics(ch):
    """motions/legs.py's closed-form leg: for targets over the reach, both sides, the pelvis
    upright or pitched forward or back (its sole's normal asked as the world's up in the pelvis'
    frame), MuJoCo's mj_kinematics puts the ankle at the target from the hip and the foot level
    in the world (both to 1e-9); beyond the reach the ankle goes REACH along the same direction."""
    import mujoco
    from warpanim.motions.legs import JOINTS, REACH, leg_ik, segments
    m = ch.mj_model
    d = mujoco.MjData(m)
    l1, l2, hip_y = segments(ch, np.zeros(1, int))
    rng = np.random.default_rng(3)
    adr = ch.qpos_column
    for side in "lr":
        for k in range(40):
            t = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.15, 0.15), -rng.uniform(0.55, 0.9)])
            pitch = 0.0 if k < 20 else rng.uniform(-0.3, 0.8)  # rad, forward about the hips
            c, s = np.cos(pitch), np.sin(pitch)
            rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # the pelvis' frame in the world's
            angles = leg_ik(*(rot.T @ t)[:, None], l1, l2, side, rot.T @ [0, 0, 1])
            d.qpos[:] = m.qpos0
            d.qpos[3:7] = [np.cos(pitch / 2), 0, np.sin(pitch / 2), 0]
            for j, a in zip(JOINTS, angles):
                d.qpos[adr(f"{j}_{side}")] = a[0]
            mujoco.mj_kinematics(m, d)
            hip = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"thigh_{side}")]
            foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"foot_{side}")
            reach = np.linalg.norm(t) <= REACH * (l1 + l2)[0]
            want = t if reach else t / np.linalg.norm(t) * REACH * (l1 + l2)[0]
            np.testing.assert_allclose(d.xpos[foot] - hip, want, atol=1e-9)
            up = d.xmat[foot].reshape(3, 3)[:, 2]
            np.testing.assert_allclose(up, [0, 0, 1], atol=1e-9)


def test_leg_ik_turned_puts_the_ankle_where_asked_and_turns_the_foot_by_mujocos_kinematics(ch):
    """motions/legs.py's leg with the foot turned: for targets over the reach, both sides, turns
    over the hips' range, MuJoCo's mj_kinematics (the pelvis upright) puts the ankle at the target
    from the hip (beyond the reach, REACH along its direction), the foot level and facing the
    turn, plus the small yaw leg_ik's own level foot has for the target turned back (all to 1e-9); kernels/legs.py's float32 twin gives the same
    angles within 2e-5 rad."""
    import mujoco
    from warpanim.kernels.legs import leg_ik_turned as leg_ik_turned_wp
    from warpanim.motions.legs import JOINTS, REACH, leg_ik, leg_ik_turned, segments
    from warpanim.rotations import heading
    m = ch.mj_model
    d = mujoco.MjData(m)
    l1, l2, _ = segments(ch, np.zeros(1, int))
    rng = np.random.default_rng(4)
    adr = ch.qpos_column
    n = 40
    t = np.stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.15, 0.15, n), -rng.uniform(0.6, 0.85, n)], 1)
    turn = rng.uniform(-0.75, 0.75, n)

    @wp.kernel
    def solve(p: wp.array(dtype=wp.vec3), turn: wp.array(dtype=float), l1: float, l2: float, sign: float,
              out: wp.array2d(dtype=float)):
        i = wp.tid()
        a, rot = leg_ik_turned_wp(p[i], turn[i], l1, l2, sign, REACH)
        for c in range(5):
            out[i, c] = a[c]
        out[i, 5] = rot

    for side in "lr":
        angles = np.stack(leg_ik_turned(*t.T, turn, l1, l2, side), 1)
        out = wp.zeros((n, 6), dtype=float, device="cpu")
        wp.launch(solve, dim=n, device="cpu", inputs=[wp.array(t.astype(np.float32), dtype=wp.vec3, device="cpu"),
                  wp.array(turn.astype(np.float32), dtype=float, device="cpu"), float(l1[0]), float(l2[0]),
                  1.0 if side == "l" else -1.0], outputs=[out])
        np.testing.assert_allclose(out.numpy(), angles, rtol=0, atol=2e-5)
        c, s = np.cos(turn), np.sin(turn)
        back = np.stack(leg_ik(c * t[:, 0] + s * t[:, 1], c * t[:, 1] - s * t[:, 0], t[:, 2], l1, l2, side), 1)
        foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"foot_{side}")
        for i in range(n):
            yaws = []
            for pose in (np.append(back[i], 0.0), angles[i]):
                d.qpos[:] = m.qpos0
                for j, a in zip(JOINTS + ("hip_rot",), pose):
                    d.qpos[adr(f"{j}_{side}")] = a
                mujoco.mj_kinematics(m, d)
                yaws.append(heading(d.xquat[foot]))
            hip = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"thigh_{side}")]
            want = t[i] * min(1.0, REACH * (l1 + l2)[0] / np.linalg.norm(t[i]))  # beyond the reach: REACH
            np.testing.assert_allclose(d.xpos[foot] - hip, want, atol=1e-9)
            np.testing.assert_allclose(d.xmat[foot].reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-9)
            np.testing.assert_allclose(yaws[1], turn[i] + yaws[0], atol=1e-9)


def test_swing_correction_puts_the_ankle_where_asked_in_the_world_by_mujocos_kinematics(ch, device):
    """The walk's swing-leg correction (kernels/legs.py, float32 on the device): for a pelvis
    tilted by roll and pitch, the planned angles (legs.py's leg_ik, float64) plus the correction
    put the ankle, by MuJoCo's mj_kinematics, where the plan puts it from the hip in the world,
    moved ``place`` sideways and at its planned height above the ground (to 1e-5 m); the other
    leg's correction is 0, none where nothing swings, and ``ramp`` scales it."""
    import mujoco
    from warpanim.motions.legs import JOINTS, leg_ik, segments, swing_correction
    from warpanim.rotations import about_y, qmul
    m, n, K = ch.mj_model, 24, 3
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    l1, l2, _ = segments(ch, np.zeros(n, int))
    adr = ch.qpos_column
    roll, pitch = rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n)
    pelvis = qmul(about_y(pitch), np.stack([np.cos(roll / 2), np.sin(roll / 2), 0 * roll, 0 * roll], 1))
    swing = np.arange(n) % 3 - 1  # none, left, right
    # within the leg's reach (0.86 m), planned and moved
    ankle = np.stack([rng.uniform(-0.25, 0.25, (n, K)), rng.uniform(-0.12, 0.12, (n, K)),
                      -rng.uniform(0.55, 0.72, (n, K)), rng.uniform(0.0, 0.05, (n, K))], -1)
    hip_z, place, ramp = rng.uniform(0.65, 0.75, n), rng.uniform(-0.1, 0.1, n), np.where(np.arange(n) < 12, 1.0, 0.5)
    corr = swing_correction(pelvis, roll, ankle, hip_z, place, l1, l2, swing, ramp, 1.0, device=device)
    assert corr.shape == (n, 2, K, len(JOINTS))
    assert np.all(corr[swing == -1] == 0) and np.all(corr[swing == 0, 1] == 0) and np.all(corr[swing == 1, 0] == 0)
    for i in np.nonzero(swing >= 0)[0]:
        side = "lr"[swing[i]]
        for k in range(K):
            planned = leg_ik(*ankle[i, k, :3, None], l1[i:i + 1], l2[i:i + 1], side)
            d.qpos[:] = m.qpos0
            d.qpos[3:7] = pelvis[i]
            for c, j in enumerate(JOINTS):
                d.qpos[adr(f"{j}_{side}")] = planned[c][0] + corr[i, swing[i], k, c] / ramp[i]
            mujoco.mj_kinematics(m, d)
            hip = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"thigh_{side}")]
            foot = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"foot_{side}")]
            want = [ankle[i, k, 0], ankle[i, k, 1] + place[i], ankle[i, k, 3] - hip_z[i]]
            np.testing.assert_allclose(foot - hip, want, atol=1e-5)


def _moving(crowd, rng):
    """Poses [n, nq] of crowd's n humanoids, every joint perturbed by N(0, 0.05) rad, turned 0.4
    rad, a little tilted, set down on the ground, and velocities [n, nv] of N(0, 0.2)."""
    from warpanim.dynamics import set_down
    n = crowd.num_variants
    q = crowd.rest_pose()
    q[:, 7:] += rng.normal(0.0, 0.05, (n, crowd.nq - 7))
    q[:, 3:7] = [np.cos(0.2), 0.02, -0.03, np.sin(0.2)]
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    return set_down(crowd, q, 5e-4), rng.normal(0.0, 0.2, (n, crowd.nv))


def test_stands_keys_kernel_poses_the_legs_as_the_numpy_balance_law_and_leg_ik_do(lib, ch):
    """stand's keys, made in a Warp kernel (kernels/stand.py, float32), are those of the float64
    numpy balance law and leg IK (motions/stand.py: balanced_pelvis, legs) for perturbed, moving
    humanoids of body scales 0.85 to 1.15, each DOF keyed once, LEAD s ahead: within 2e-5 rad."""
    from warpanim.dynamics import forward_kinematics
    from warpanim.motions.legs import REACH, segments
    from warpanim.motions.stand import LEAD, balanced_pelvis, legs
    stand, n = lib["stand"], 16
    rng = np.random.default_rng(3)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    q, qd = _moving(crowd, rng)
    params = {"time": np.full(n, 5.0), "kp": rng.uniform(0.2, 1.0, n), "kd": rng.uniform(0.0, 0.3, n)}
    keys = stand.keys(np.full(n, 0.5), MovementState(crowd, q, qd, None, np.zeros(n), device="cpu"), params)
    var = np.arange(n)
    x = forward_kinematics(crowd, q).astype(float)
    l1, l2, _ = segments(crowd, var)
    want = legs(crowd, x, q, var, balanced_pelvis(crowd, x, qd, var, params["kp"], params["kd"]), REACH * (l1 + l2))
    for dof in stand.dofs:
        times, values = keys[dof]
        np.testing.assert_allclose(times, LEAD, rtol=1e-6)
        np.testing.assert_allclose(values[:, 0], want.get(dof, np.zeros(n)), rtol=0, atol=2e-5, err_msg=dof)


POSTURES = {  # the poses of motions/posture.py's docstring, at the share 1: {dof or law's part: (parameter, factor)}
    "squat": {"bend": ("depth", 1.0), "pitch": ("depth", 0.3), "spine_flex": ("depth", 0.2),
              "shoulder_flex_l": ("depth", 0.8), "shoulder_flex_r": ("depth", 0.8)},
    "bow": {"pitch": ("depth", 0.5), "spine_flex": ("depth", 0.5), "neck_flex": ("depth", 0.4)},
    "weight_shift": {"toward": ("side", "share")}}


@pytest.mark.parametrize("name", POSTURES)
def test_a_postures_keys_kernel_keys_it_as_the_float64_balance_law_and_leg_ik_do(lib, ch, name):
    """squat's, bow's and weight_shift's keys, made in a Warp kernel (kernels/posture.py,
    float32), are those of the float64 numpy balance law and leg IK (motions/stand.py:
    balanced_pelvis with its goal moved toward a foot, legs for a pitched pelvis) for the pose
    their docs give, a smoothstep of it over ``time``, held, and back, for perturbed, moving
    humanoids of body scales 0.85 to 1.15 anywhere in the movement, at every key time: within
    5e-5 rad."""
    from warpanim.dynamics import centre_of_mass_velocity, forward_kinematics
    from warpanim.motions.jump import LEADS
    from warpanim.motions.legs import REACH, segments
    from warpanim.motions.stand import balanced_pelvis, legs
    m, n = lib[name], 16
    rng = np.random.default_rng(5)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    q, qd = _moving(crowd, rng)
    params = {p.name: rng.uniform(*p.domain, n) for p in m.params}
    params["time"] = np.minimum(params["time"], 2.0)
    t = rng.uniform(0.0, 1.0, n) * m.duration(params)
    keys = m.keys(t, MovementState(crowd, q, qd, None, np.zeros(n), device="cpu"), params)
    var = np.arange(n)
    x = forward_kinematics(crowd, q).astype(float)
    l1, l2, _ = segments(crowd, var)
    v = centre_of_mass_velocity(crowd, q, qd)
    target = {k: params[a] * (b if isinstance(b, float) else params[b]) for k, (a, b) in POSTURES[name].items()}
    assert set(target) - {"bend", "pitch", "toward"} <= set(m.dofs)
    for k, lead in enumerate(LEADS):
        u = t + lead
        rise = np.clip(u / params["time"], 0, 1)
        fall = np.clip((u - params["time"] - params["hold"]) / params["time"], 0, 1)
        f = np.where(u < params["time"] + params["hold"], rise * rise * (3 - 2 * rise), 1 - fall * fall * (3 - 2 * fall))
        share = lambda part: f * target.get(part, 0.0)  # noqa: E731
        pelvis = balanced_pelvis(crowd, x, v, var, params["kp"], params["kd"], toward=share("toward"))
        height = np.minimum(np.sqrt(l1 ** 2 + l2 ** 2 + 2 * l1 * l2 * np.cos(share("bend"))), REACH * (l1 + l2))
        want = legs(crowd, x, q, var, pelvis, height, pitch=share("pitch"))
        for dof in m.dofs:
            times, values = keys[dof]
            np.testing.assert_allclose(times[:, k], lead, rtol=1e-6)
            expect = want[dof] if dof in want else share(dof)
            np.testing.assert_allclose(values[:, k], expect, rtol=0, atol=5e-5, err_msg=f"{dof}, key {k}")


def _first_tick_then_later(m, crowd, rng, params, ends):
    """Movement m's keys for crowd's perturbed, moving humanoids at t [n] s into it (uniform over
    its ``time``, but the first two in the middle of its swings: its parts end at ``ends`` [n,
    4]), its records kept from a first tick at t = 0 in other poses, the body moved since:
    (keys, state, t, (q at the first tick, q, qd))."""
    n = crowd.num_variants
    sim_state = lambda t, q, qd: MovementState(crowd, q, qd, None, t, device="cpu")  # noqa: E731
    q0, qd0 = _moving(crowd, rng)
    memo = sim_state(np.zeros(n), q0, qd0)
    m.keys(np.zeros(n), memo, params)  # the first tick: what the movement keeps of where it began
    q, qd = _moving(crowd, rng)
    q[:, :2] += rng.normal(0.0, 0.05, (n, 2))  # the body moved since
    t = rng.uniform(0.0, 1.0, n) * params["time"]
    t[0], t[1] = 0.5 * (ends[0, 0] + ends[0, 1]), 0.5 * (ends[1, 2] + ends[1, 3])  # in the first swing, the second
    state = sim_state(t, q, qd)
    state.memo = memo.memo
    return m.keys(t, state, params), state, t, (q0, q, qd)


@pytest.mark.parametrize("name", ["step_left", "step_right"])
def test_a_side_steps_keys_kernel_keys_it_as_the_float64_balance_law_and_leg_ik_do(lib, ch, name):
    """step_left's and step_right's keys, made in a Warp kernel (kernels/side_step.py, float32),
    are those of the float64 numpy balance law and leg IK (motions/stand.py) for the five parts
    of motions/side_step.py's docstring (their times as it gives them), for perturbed, moving humanoids of body scales 0.85 to
    1.15 anywhere in the step, at every key time, the swing feet going from where the feet were
    when the step began (kept from its first tick): within 5e-5 rad; the foot that swings is
    the one lifted."""
    from warpanim.dynamics import centre_of_mass_velocity, forward_kinematics
    from warpanim.motions.jump import LEADS
    from warpanim.motions.legs import REACH, segments
    from warpanim.motions.side_step import part_ends
    from warpanim.motions.stand import balanced_pelvis, legs
    from warpanim.rotations import heading
    m, n, side = lib[name], 16, 1.0 if name == "step_left" else -1.0
    rng = np.random.default_rng(6)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    params = {p.name: rng.uniform(*p.domain, n) for p in m.params}
    keys, state, t, (q0, q, qd) = _first_tick_then_later(m, crowd, rng, params, part_ends(params["time"]))
    var = np.arange(n)
    x0, x = forward_kinematics(crowd, q0).astype(float), forward_kinematics(crowd, q).astype(float)
    start = np.stack([x0[:, crowd.body_names.index(f"foot_{s}"), :2] for s in "lr"], 1)
    l1, l2, hip_y = segments(crowd, var)
    v = centre_of_mass_velocity(crowd, q, qd)
    yaw = heading(q[:, 3:7])
    left = np.stack([-np.sin(yaw), np.cos(yaw)], 1)
    T, width, share = params["time"], params["width"], params["share"]
    ramp = lambda u, a, b: np.clip((u - a) / (b - a), 0, 1) ** 2 * (3 - 2 * np.clip((u - a) / (b - a), 0, 1))  # noqa: E731
    a, b, c, d = part_ends(T).T
    np.testing.assert_allclose(part_ends(2.8), [0.18 * 2.8, 0.3 * 2.8, 0.7 * 2.8, 0.82 * 2.8])  # as documented
    swing = np.minimum(0.12 * T, 0.34)
    np.testing.assert_allclose(np.stack([b - a, d - c, T - d], 1), np.stack([swing, swing, (T - 2 * swing) * 18 / 76], 1))
    depth = REACH * (l1 + l2)
    far = (2 * hip_y + width) * (1 + share) / 2 - hip_y
    low = depth - np.sqrt(np.maximum(depth ** 2 - far ** 2, 0))
    swings = [(a, b), (c, d)] if side > 0 else [(c, d), (a, b)]  # the left foot's, the right's
    for k, lead in enumerate(LEADS):
        u = t + lead
        drop = low * (ramp(u, 0, a) - ramp(u, d, T))
        toward = side * share * (2 * ramp(u, b, c) - ramp(u, 0, a) - ramp(u, d, T))
        pelvis = balanced_pelvis(crowd, x, v, var, params["kp"], params["kd"], toward=toward)
        for j, s in enumerate("lr"):
            u0, u1 = swings[j]
            swinging = (u > u0) & (u < u1)
            target = start[:, j] + (ramp(u, u0, u1) * side * width)[:, None] * left
            lifted = params["lift"] * crowd.body_scale * np.sin(np.pi * np.clip((u - u0) / (u1 - u0), 0, 1))
            ankles = np.stack([target, target], 1)
            want = legs(crowd, x, q, var, pelvis, depth - drop - np.where(swinging, lifted, 0.0), ankles, swinging)
            for joint in ("hip_flex", "hip_abd", "knee_flex", "ankle_flex", "ankle_inv"):
                times, values = keys[f"{joint}_{s}"]
                np.testing.assert_allclose(times[:, k], lead, rtol=1e-6)
                np.testing.assert_allclose(values[:, k], want[f"{joint}_{s}"], rtol=0, atol=5e-5,
                                           err_msg=f"{joint}_{s}, key {k}")
    for dof in ("spine_flex", "spine_bend", "hip_rot_l", "hip_rot_r"):  # straight, as the legs' closed form takes them
        np.testing.assert_array_equal(keys[dof][1], 0.0)
    lead_swings, trail_swings = (t > a) & (t < b), (t > c) & (t < d)
    assert lead_swings.any() and trail_swings.any()  # both swings are among the instances
    np.testing.assert_array_equal(m.lifted(t, state, params), np.stack(
        [lead_swings, trail_swings] if side > 0 else [trail_swings, lead_swings], 1))


def test_the_turns_keys_kernel_keys_it_as_the_float64_balance_law_and_turned_leg_ik_do(lib, ch):
    """turn's keys, made in a Warp kernel (kernels/turn.py, float32), are those of the float64
    numpy balance law and turned leg IK (motions/stand.py, motions/legs.py: leg_ik_turned) for
    the five parts of motions/turn.py's docstring, for perturbed, moving humanoids of body scales
    0.85 to 1.15, turning either way, anywhere in the turn, at every key time: the pelvis turned
    half the angle over part 3 and half over part 5, each swing foot going from where it stood
    (kept from the first tick) turned about the ankles' middle there, and turning as much: within
    5e-5 rad; the foot that swings is the one lifted."""
    from warpanim.dynamics import centre_of_mass_velocity, forward_kinematics
    from warpanim.motions.jump import LEADS
    from warpanim.motions.legs import JOINTS, REACH, leg_ik_turned, segments
    from warpanim.motions.side_step import part_ends
    from warpanim.motions.stand import balanced_pelvis
    from warpanim.motions.turn import SWING
    from warpanim.rotations import heading
    m, n = lib["turn"], 16
    rng = np.random.default_rng(8)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    params = {p.name: rng.uniform(*p.domain, n) for p in m.params}
    keys, state, t, (q0, q, qd) = _first_tick_then_later(m, crowd, rng, params, part_ends(params["time"], SWING))
    var = np.arange(n)
    x0, x = forward_kinematics(crowd, q0).astype(float), forward_kinematics(crowd, q).astype(float)
    feet = [crowd.body_names.index(f"foot_{s}") for s in "lr"]
    start, start_yaw = x0[:, feet, :2], heading(x0[:, feet, 3:])
    about, h0 = start.mean(1), heading(q0[:, 3:7])
    l1, l2, hip_y = segments(crowd, var)
    v = centre_of_mass_velocity(crowd, q, qd)
    T, angle, share = params["time"], params["angle"], params["share"]
    side = np.where(angle >= 0, 1.0, -1.0)
    ramp = lambda u, a, b: _smooth((u - a) / (b - a))  # noqa: E731
    a, b, c, d = part_ends(T, SWING).T
    np.testing.assert_allclose(b - a, np.minimum(0.25 * T, 0.6))  # as documented
    depth = REACH * (l1 + l2)
    low = depth - np.sqrt(depth ** 2 - (hip_y * share) ** 2)
    for k, lead in enumerate(LEADS):
        u = t + lead
        h = h0 + 0.5 * angle * (ramp(u, b, c) + ramp(u, d, T))
        toward = side * share * (2 * ramp(u, b, c) - ramp(u, 0, a) - ramp(u, d, T))
        pelvis = balanced_pelvis(crowd, x, v, var, params["kp"], params["kd"], toward=toward)
        fwd, left = np.stack([np.cos(h), np.sin(h)], 1), np.stack([-np.sin(h), np.cos(h)], 1)
        for j, s in enumerate("lr"):
            u0, u1 = np.where((angle >= 0) == (j == 0), a, c), np.where((angle >= 0) == (j == 0), b, d)
            swinging = (u > u0) & (u < u1)
            turn = angle * ramp(u, u0, u1)
            rel = start[:, j] - about
            turned = about + np.stack([np.cos(turn) * rel[:, 0] - np.sin(turn) * rel[:, 1],
                                       np.sin(turn) * rel[:, 0] + np.cos(turn) * rel[:, 1]], 1)
            foot = np.where(swinging[:, None], turned, x[:, feet[j], :2])
            facing = np.where(swinging, start_yaw[:, j] + turn, heading(x[:, feet[j], 3:]))
            down = depth - low * (ramp(u, 0, a) - ramp(u, d, T)) - np.where(
                swinging, params["lift"] * crowd.body_scale * np.sin(np.pi * np.clip((u - u0) / (u1 - u0), 0, 1)), 0)
            rel = foot - (pelvis + ((1 - 2 * j) * hip_y)[:, None] * left)
            off = (facing - h + np.pi) % (2 * np.pi) - np.pi
            want = leg_ik_turned((rel * fwd).sum(1), (rel * left).sum(1), -down, off, l1, l2, s)
            for joint, expect in zip(JOINTS + ("hip_rot",), want):
                times, values = keys[f"{joint}_{s}"]
                np.testing.assert_allclose(times[:, k], lead, rtol=1e-6)
                np.testing.assert_allclose(values[:, k], expect, rtol=0, atol=5e-5, err_msg=f"{joint}_{s}, key {k}")
    for dof in ("spine_flex", "spine_bend"):
        np.testing.assert_array_equal(keys[dof][1], 0.0)
    lead_swings, trail_swings = (t > a) & (t < b), (t > c) & (t < d)
    assert lead_swings.any() and trail_swings.any() and (angle < 0).any() and (angle > 0).any()
    left_leads = angle >= 0
    np.testing.assert_array_equal(m.lifted(t, state, params), np.stack(
        [np.where(left_leads, lead_swings, trail_swings), np.where(left_leads, trail_swings, lead_swings)], 1))


def _jump_keys(crowd, t, q, qd, feet, left, down, params):
    """The jump's keys {dof: values [n, K]} and its records (left, down) after the tick, in
    float64 numpy: the law of motions/jump.py as it ran on the host before its kernel."""
    from warpanim.dynamics import centre_of_mass_velocity, forward_kinematics
    from warpanim.motions.jump import ABSORB, AIR, BALANCE_AT, LEADS, LEAN, RECOVER
    from warpanim.motions.legs import REACH, SIDE_SIGN, centre_of_mass, segments
    from warpanim.motions.stand import MID_FOOT, balanced_pelvis, legs
    from warpanim.rotations import heading
    n = len(q)
    var = np.arange(n)
    p = {k: np.asarray(params[k], float) for k in ("depth", "crouch", "hold", "push", "land")}
    ts = crowd.body_scale[var] ** (0.5 * np.asarray(params["similar"], float))  # the jump's clock: t / ts
    start = p["crouch"] + p["hold"]
    off = start + p["push"]
    left = left | ((t / ts > start) & ~feet)
    down = np.where(np.isinf(down) & ((left & feet) | (~left & (t / ts >= off + 0.1))), t, down)
    u = (t[:, None] + LEADS) / ts[:, None]
    d, la = p["depth"][:, None], p["land"][:, None]
    push = np.clip((u - start[:, None]) / p["push"][:, None], 0.0, 1.0)
    bend = d * _smooth(u / p["crouch"][:, None])
    bend = np.where(u >= start[:, None], d * np.cos(0.5 * np.pi * push), bend)
    since = u - (down / ts)[:, None]
    air = (u >= off[:, None]) & (since < 0)
    bend = np.where(air, AIR * _smooth((u - off[:, None]) / 0.1), bend)
    landing = np.where(since < ABSORB, AIR + (la - AIR) * _smooth(since / ABSORB),
                       la * (1 - _smooth((since - ABSORB) / RECOVER)))
    bend = np.where(since >= 0, landing, bend)
    l1, l2, hip_y = segments(crowd, var)
    L1, L2 = l1[:, None], l2[:, None]
    height = np.minimum(np.sqrt(L1 ** 2 + L2 ** 2 + 2 * L1 * L2 * np.cos(bend)), REACH * (L1 + L2))
    x = forward_kinematics(crowd, q).astype(float)
    v = np.where((t >= down)[:, None], centre_of_mass_velocity(crowd, q, qd)[:, :2], qd[:, :2])
    kd = np.where(t >= down, params["land_kd"], params["kd"])
    pelvis = balanced_pelvis(crowd, x, v, var, params["kp"], kd, BALANCE_AT)
    com = centre_of_mass(crowd, x, var)
    h = np.maximum(com[:, 2] - x[:, crowd.body_names.index("foot_l"), 2], 0.1)
    capture = com[:, :2] + qd[:, :2] * np.sqrt(h / 9.81)[:, None]
    yaw = heading(q[:, 3:7])
    fwd, side = np.stack([np.cos(yaw), np.sin(yaw)], 1), np.stack([-np.sin(yaw), np.cos(yaw)], 1)
    mid = capture - (MID_FOOT[0] * crowd.body_scale[var])[:, None] * fwd
    ankles = np.stack([mid + (SIDE_SIGN[s] * hip_y)[:, None] * side for s in "lr"], 1)
    out = legs(crowd, x, q, var, pelvis, height, ankles, ~feet | np.any(air, 1))
    out["spine_flex"], out["spine_bend"] = LEAN * bend, np.zeros_like(bend)
    return out, left, down


def test_jumps_keys_kernel_keys_the_jump_as_its_float64_law_does(lib, ch):
    """jump's keys, made in a Warp kernel (kernels/jump.py, float32), are those of the jump's law
    in float64 numpy (_jump_keys) for perturbed, moving humanoids of body scales 0.85 to 1.15 at
    every phase of the jump (crouch, hold, push, flight with the feet sent below the capture
    point, touch-down, landing), its times made similar to body scale 1 by random shares, some
    feet on the ground and some not: within 5e-5 rad; and both keep the same records (both feet
    have left the ground; the touch-down)."""
    from warpanim.dynamics import set_down
    from warpanim.motions.jump import LEADS
    jump, n = lib["jump"], 24
    rng = np.random.default_rng(5)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    q = crowd.rest_pose()
    q[:, 7:] += rng.normal(0.0, 0.05, (n, crowd.nq - 7))
    q[:, 3:7] = [np.cos(0.2), 0.02, -0.03, np.sin(0.2)]
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    q = set_down(crowd, q, 5e-4)
    q[n // 2:, 2] += 0.1  # half of them in the air
    qd = rng.normal(0.0, 0.3, (n, crowd.nv))
    params = {"depth": rng.uniform(0.5, 1.2, n), "crouch": rng.uniform(0.3, 0.6, n), "hold": rng.uniform(0, 0.2, n),
              "push": rng.uniform(0.15, 0.35, n), "land": rng.uniform(0.4, 1.0, n), "kp": rng.uniform(0.2, 1.0, n),
              "kd": rng.uniform(0.0, 0.3, n), "land_kd": rng.uniform(0.0, 0.5, n), "similar": rng.uniform(0.0, 1.0, n)}
    t = rng.uniform(0.05, 2.0, n)
    feet = np.arange(n) < n // 2
    support = np.zeros((n, len(crowd.support_point_names)), bool)
    support[:, crowd.support_group("feet")] = feet[:, None]
    left = rng.random(n) < 0.5
    down = np.where(rng.random(n) < 0.5, np.inf, t - rng.uniform(0.0, 0.8, n))
    memo = {}
    state = MovementState(crowd, q, qd, support, t, memo=memo, device="cpu")
    state.keep("left", left.astype(np.int32))
    state.keep("down", np.where(np.isinf(down), 1e30, down))
    state.on_device("left", (), int).assign(left.astype(np.int32))
    state.on_device("down", (), float).assign(np.where(np.isinf(down), 1e30, down).astype(np.float32))
    keys = jump.keys(t, state, params)
    want, left_after, down_after = _jump_keys(crowd, t, q, qd, feet, left, down, params)
    for dof in jump.dofs:
        times, values = keys[dof]
        np.testing.assert_allclose(times, np.broadcast_to(LEADS, times.shape), rtol=1e-6)
        np.testing.assert_allclose(values, want[dof], rtol=0, atol=5e-5, err_msg=dof)
    np.testing.assert_array_equal(state.kept("left") == 1, left_after)
    got = state.kept("down")
    np.testing.assert_array_equal(got >= 1e29, np.isinf(down_after))
    np.testing.assert_allclose(got[~np.isinf(down_after)], down_after[~np.isinf(down_after)], rtol=1e-6)


def test_stand_keeps_perturbed_humanoids_up_where_the_held_pose_tips(lib, ch, device):
    """32 humanoids, every joint perturbed by N(0, 0.05 rad), set down on the ground: after 3 s,
    stand keeps at least 28 upright (the share of 128 at 6 s on the CPU: 89 %, stand.py), the pose
    held by keys at most 4 (8 % in the benchmark)."""
    n = 32
    q = np.repeat(ch.rest_pose(), n, 0)
    q[:, 7:] = np.clip(q[:, 7:] + np.random.default_rng(0).normal(0.0, 0.05, (n, ch.nq - 7)),
                       ch.dof_range[6:, 0], ch.dof_range[6:, 1])
    q = wa.dynamics.set_down(ch, q, depth=5e-4)
    up = {}
    for name in ("stand", "keys"):
        sim = wa.Simulation(ch, n, device=device)
        sim.set_state(q, np.zeros((n, ch.nv)))
        rest = ch.rest_pose()[0]
        for k, dof in enumerate(ch.dof_names[6:], 6):
            if name == "keys" or dof not in lib["stand"].dofs:
                sim.set_keys(dof, [0.5], np.full((n, 1), rest[ch.qpos_column(k)]))
        if name == "stand":
            wa.Scheduler(sim, lib["stand"], params={"time": 3.0}, tick=0.01).run(duration=3.0)
        else:
            sim.step(3000)
        up[name] = int(((sim.q[:, 2] > 0.75) & (sim.status == 0)).sum())
    assert up["stand"] >= 28 and up["keys"] <= 4, up


@pytest.mark.parametrize("name", ["squat", "bow", "weight_shift", "greet", "step_left", "step_right"])
def test_balanced_postures_and_steps_keep_standing_humanoids_up_where_their_keyed_versions_topple(lib, device, name):
    """4 humanoids of body scale 0.85 to 1.15, set down on the ground, stand 1 s, then the
    movement at its defaults, then stand 2 s: the balanced posture or side step
    (motions/posture.py, motions/side_step.py; greet, whose bow is one) ends with all 4 upright
    and no condition failed; its keyed version (benchmarks/keyed/: the same pose, or hip and
    knee angles for the step, as keys) with none upright."""
    from warpanim.dynamics import set_down
    from warpanim.scheduler import DONE
    runs = {"balanced": lib[name]}
    if name != "greet":
        runs["keyed"] = wa.load_movement(pathlib.Path(__file__).parents[1] / "benchmarks" / "keyed" / f"{name}.toml")
    up = {}
    for kind, m in runs.items():
        ch = wa.load_character("humanoid").with_variants(body_scale=np.linspace(0.85, 1.15, 4))
        sim = wa.Simulation(ch, 4, device=device)
        sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((4, ch.nv)))
        sched = wa.Scheduler(sim, CompoundMovement("posture", [[lib["stand"], m, lib["stand"]]]),
                             params={"stand.time": 1.0, "stand#2.time": 2.0}, tick=0.01)
        sched.run()
        up[kind] = int(((sim.q[:, 2] > 0.75 * ch.body_scale) & (np.asarray(sched.status) == DONE)).sum())
    assert up == {kind: 4 if kind == "balanced" else 0 for kind in runs}, up


def test_turn_turns_standing_humanoids_in_place_where_the_keyed_turn_does_not(lib, device):
    """4 humanoids of body scale 0.85 to 1.15, set down on the ground, stand 1 s, turn by 0.5,
    -0.5, 0.75 and -0.75 rad, stand 2 s: with the balanced turn all 4 end upright, the turn done,
    facing the angle within 0.15 rad, their feet within 0.05 m of where they stood turned about
    their middle; with the keyed one it replaced (benchmarks/keyed/turn.toml) none does."""
    from warpanim.dynamics import forward_kinematics, set_down
    from warpanim.rotations import heading
    from warpanim.scheduler import DONE
    angle = np.array([0.5, -0.5, 0.75, -0.75])
    keyed = wa.load_movement(pathlib.Path(__file__).parents[1] / "benchmarks" / "keyed" / "turn.toml")
    turned = {}
    for kind, m in (("balanced", lib["turn"]), ("keyed", keyed)):
        ch = wa.load_character("humanoid").with_variants(body_scale=np.linspace(0.85, 1.15, 4))
        sim = wa.Simulation(ch, 4, device=device)
        sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((4, ch.nv)))
        feet = [ch.body_names.index(f"foot_{s}") for s in "lr"]
        before = forward_kinematics(ch, sim.q)[:, feet, :2]
        sched = wa.Scheduler(sim, CompoundMovement("turning", [[lib["stand"], m, lib["stand"]]]),
                             params={"stand.time": 1.0, "stand#2.time": 2.0, "turn.angle": angle}, tick=0.01)
        sched.run()
        about = before.mean(1, keepdims=True)
        c, s, rel = np.cos(angle)[:, None], np.sin(angle)[:, None], before - about
        want = about + np.stack([c * rel[..., 0] - s * rel[..., 1], s * rel[..., 0] + c * rel[..., 1]], -1)
        placed = np.abs(forward_kinematics(ch, sim.q)[:, feet, :2] - want).max((1, 2)) < 0.05
        facing = np.abs(heading(sim.q[:, 3:7]) - angle) < 0.15
        turned[kind] = int(((sim.q[:, 2] > 0.75 * ch.body_scale) & (np.asarray(sched.status) == DONE)
                            & facing & placed).sum())
    assert turned == {"balanced": 4, "keyed": 0}, turned


def test_a_walk_starts_from_a_narrow_or_wide_stance_and_after_a_turn_or_a_side_step(lib, device):
    """4 humanoids of body scale 0.85 to 1.15, set down with both hips adducted by 0.03 rad (the
    feet about 5 cm closer than in the rest pose), stand 1 s and walk_steps; 4 with them abducted
    by 0.03 rad (5 cm wider), likewise; and 4 set down in the rest pose that stand 1 s, turn 0.5
    rad and walk_steps, and 4 that step_left and walk_steps: all 16 end upright and done, the
    turned ones walked off along their new heading (within 0.3 rad of it). (Before the walk's
    weight shift had feedback and the turn settled, 25 % of 64 walked from a stance 1.7 cm
    narrower and none after the turn; before the shift was made to start where the CoM does and
    the legs kept their sideways offset until their first swing, 8 % of 64 walked from 3.4 cm
    narrower and 53 % after step_left; docs/motions-log.md.)"""
    from warpanim.dynamics import set_down
    from warpanim.scheduler import DONE
    ch = wa.load_character("humanoid").with_variants(body_scale=np.linspace(0.85, 1.15, 4))
    adr = ch.qpos_column
    stances = {}
    for name, by in (("narrow", -0.03), ("wide", 0.03)):
        stances[name] = ch.rest_pose().copy()
        for dof in ("hip_abd_l", "hip_abd_r", "ankle_inv_l", "ankle_inv_r"):
            stances[name][:, adr(dof)] += by
    runs = {name: (q0, [lib["stand"], lib["walk_steps"]]) for name, q0 in stances.items()}
    runs |= {"turned": (ch.rest_pose(), [lib["stand"], lib["turn"], lib["walk_steps"]]),
             "stepped": (ch.rest_pose(), [lib["stand"], lib["step_left"], lib["walk_steps"]])}
    for name, (q0, parts) in runs.items():
        sim = wa.Simulation(ch, 4, device=device)
        sim.set_state(set_down(ch, q0, 5e-4), np.zeros((4, ch.nv)))
        sched = wa.Scheduler(sim, CompoundMovement(name, [parts]), params={"stand.time": 1.0}, tick=0.01)
        sched.run()
        assert np.all((sim.q[:, 2] > 0.75 * ch.body_scale) & (np.asarray(sched.status) == DONE)), name
        if name == "turned":
            walked = np.arctan2(sim.q[:, 1], sim.q[:, 0])  # from where they stood, at the origin
            np.testing.assert_allclose(walked, 0.5, atol=0.3)


def test_walk_and_wave_keeps_the_walkers_up_with_the_arm_raised_overhead(lib, device):
    """4 humanoids of body scale 0.85 to 1.15, set down on the ground: walk_and_wave (six steps of
    walk_steps, the wave starting 1.5 s after the walk) ends with all 4 upright, done, at least
    1.4 m further on (six steps of 0.3 m, the last closing), the right arm raised overhead
    (shoulder_abd_r past 2 rad) while they walk (before 3.8 s: their last step ends 3.9 to 4.5 s
    in, by body scale)."""
    from warpanim.dynamics import set_down
    from warpanim.scheduler import DONE
    ch = wa.load_character("humanoid").with_variants(body_scale=np.linspace(0.85, 1.15, 4))
    sim = wa.Simulation(ch, 4, device=device)
    sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((4, ch.nv)))
    sched = wa.Scheduler(sim, lib["walk_and_wave"], tick=0.01)
    abd = ch.qpos_column("shoulder_abd_r")
    raised, x0 = np.zeros(4, bool), sim.q[:, 0].copy()
    while sched.running.any():
        sched.run(duration=0.1)
        raised |= (sim.time < 3.8) & (sim.q[:, abd] > 2.0)
    assert np.all((sim.q[:, 2] > 0.75 * ch.body_scale) & (np.asarray(sched.status) == DONE))
    assert np.all(sim.q[:, 0] - x0 > 1.4) and raised.all()


def _smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3 - 2 * u)


def _seat_state(crowd, rng, m, t, record, on_seat=None):
    """A MovementState of crowd's perturbed, moving humanoids at t [n] s into seat movement m,
    its record kept as ``record`` (sit_down's [n], stand_up's [n, 6]), the seat group's support
    points touching where ``on_seat`` [n] is set, no other."""
    q, qd = _moving(crowd, rng)
    n = crowd.num_variants
    support = np.zeros((n, len(crowd.support_point_names)), bool)
    if on_seat is not None:
        support[np.ix_(on_seat, crowd.support_group("seat"))] = True
    state = MovementState(crowd, q, qd, support, t, device="cpu")
    state.on_device("record", np.shape(record)[1:], float).assign(np.asarray(record, np.float32))
    return state, q, qd


@pytest.mark.parametrize("name", ["sit_down", "stand_up"])
def test_the_seat_movements_keys_kernels_key_them_as_their_float64_laws_do(lib, ch, name):
    """sit_down's and stand_up's keys, made in Warp kernels (kernels/seat.py, float32), are those
    of the float64 numpy balance law and leg IK (motions/stand.py) for the laws kernels/seat.py's
    docstrings give, for perturbed, moving humanoids of body scales 0.85 to 1.15, every parameter
    drawn over its domain, anywhere in the movement and in either state of its record (sit_down:
    the seat touched or not, touching now or not; stand_up: leaning or rising, the feet moved
    toward below the hips while it leans), at every key time: within 5e-5 rad.
    stand_up's first tick keeps the pose it starts from, and it starts to rise on the tick the
    CoM, led by LEAD s of its velocity, is over the middle of the feet."""
    from warpanim.dynamics import centre_of_mass_velocity, forward_kinematics
    from warpanim.kernels import seat as K
    from warpanim.motions.jump import LEADS
    from warpanim.motions.legs import REACH, centre_of_mass, segments
    from warpanim.motions.stand import MID_FOOT, balanced_pelvis, legs
    from warpanim.rotations import heading
    m, n = lib[name], 32
    rng = np.random.default_rng(9)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    s, var = crowd.body_scale, np.arange(n)
    params = {p.name: rng.uniform(*p.domain, n) for p in m.params}
    t = rng.uniform(0.05, 1.5, n) * m.duration(params)
    l1, l2, hip_y = segments(crowd, var)
    lerp = lambda a, b, f: a + (b - a) * f  # noqa: E731
    on_seat = rng.uniform(size=n) < 0.5
    if name == "sit_down":
        record = np.where(rng.uniform(size=n) < 0.5, -1.0, rng.uniform(0.35, 0.6, n))
    else:
        leaning = rng.uniform(size=n) < 0.5
        record = np.stack([rng.uniform(0.35, 0.55, n), rng.uniform(-0.1, 0.6, n), rng.uniform(0.0, 0.6, n),
                           rng.uniform(0.0, 0.5, n), np.where(leaning, K.LEANING, rng.uniform(0.0, 1.6, n)),
                           np.where(leaning, 1e9, t - rng.uniform(0.0, 1.0, n))], 1)
    state, q, qd = _seat_state(crowd, rng, m, t, record, on_seat)
    keys = m.keys(t, state, params)
    x = forward_kinematics(crowd, q).astype(float)
    v = centre_of_mass_velocity(crowd, q, qd)
    here = x[:, crowd.body_names.index("pelvis"), :2]
    feet = [crowd.body_names.index(f"foot_{k}") for k in "lr"]
    ankle = x[:, feet, 2].mean(1)
    yaw = heading(q[:, 3:7])
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], 1)
    if name == "sit_down":  # its record's update: the hips' height above the ankles where the seat first touches
        first = on_seat & (record < 0)
        record = np.where(first, x[:, crowd.body_names.index("pelvis"), 2] - ankle, record)
        np.testing.assert_allclose(state.kept("record"), record, rtol=1e-6, atol=1e-6)
        assert first.any() and (on_seat & ~first).any() and (~on_seat & (record >= 0)).any() and (record < 0).any()
    if name == "stand_up":  # its record's update: rising from this tick on where the CoM is over the feet
        from warpanim.rotations import qrot
        mid = np.mean([x[:, b, :2] + qrot(x[:, b, 3:], MID_FOOT * s[:, None])[:, :2] for b in feet], 0)
        over = ((centre_of_mass(crowd, x, var)[:, :2] - mid + K.LEAD * v[:, :2]) * fwd).sum(1) >= 0
        lean = lambda u: _smooth(u / params["lean"]) + K.FURTHER * _smooth(u / params["lean"] - 1)  # noqa: E731
        rises = leaning & over
        record[rises, 4], record[rises, 5] = lean(t)[rises], t[rises]
        np.testing.assert_allclose(state.kept("record"), record, rtol=1e-6, atol=1e-6)
        assert rises.any() and (leaning & ~over).any() and (~leaning).any()  # each case is among them
    for k, lead in enumerate(LEADS):
        u = t + lead
        if name == "sit_down":
            g, r = _smooth(u / params["time"]), _smooth((u - params["time"]) / params["settle"])
            seated = params["height"] + K.HIPS * s - ankle
            height = lerp(lerp(REACH * (l1 + l2), seated + K.CLEAR * s, g), seated - K.CLEAR * s, r)
            height = np.where(record >= 0, np.maximum(height, record - K.PRESS * s * np.where(on_seat, 1, 3)), height)
            ref = MID_FOOT - np.outer(g * params["back"], [1.0, 0.0, 0.0])
            pelvis = here + (1 - r)[:, None] * (balanced_pelvis(crowd, x, v, var, params["kp"], params["kd"], ref)
                                                - here)
            pitch = lerp(g * params["pitch"], K.SEATED_PITCH, r)
            spine, arms = lerp(g * params["spine"], K.SEATED_SPINE, r), lerp(g * params["arms"], K.SEATED_ARMS, r)
        else:
            g = np.where(record[:, 4] == K.LEANING, lean(u), np.minimum(lean(u), record[:, 4]))
            rise = (u - record[:, 5]) / params["time"]
            height = lerp(record[:, 0], REACH * (l1 + l2), _smooth(rise))
            hold = 1 - _smooth((rise - K.HOLD) / (1 - K.HOLD))
            pelvis = here + _smooth(rise / K.FADE)[:, None] * (
                balanced_pelvis(crowd, x, v, var, params["kp"], params["kd"]) - here)
            zk = l2 * np.cos(K.TILT)
            most = l2 * np.sin(K.TILT) - np.sqrt(np.maximum(l1 ** 2 - (height - zk) ** 2, 0))
            over = np.where(rise > 0, np.maximum(((pelvis - x[:, feet, :2].mean(1)) * fwd).sum(1) - most, 0), 0)
            pelvis = pelvis - over[:, None] * fwd
            pitch = lerp(record[:, 1], params["pitch"], g) * hold
            spine = lerp(record[:, 2], params["spine"], np.minimum(g, 1)) * hold
            arms = lerp(record[:, 3], params["arms"], np.minimum(g, 1)) * hold
        ankles = x[:, feet, :2]
        if name == "stand_up":  # while it leans, the feet set down below their hips, sideways
            left = np.stack([-np.sin(yaw), np.cos(yaw)], 1)
            under = 1 - _smooth(rise / K.FADE)
            for j, sign in enumerate((1.0, -1.0)):
                off = sign * hip_y - ((ankles[:, j] - pelvis) * left).sum(1)
                ankles[:, j] += (under * off)[:, None] * left
        want = legs(crowd, x, q, var, pelvis, np.minimum(height, REACH * (l1 + l2)), ankles, np.ones(n, bool),
                    pitch=pitch)
        want.update(spine_flex=spine, shoulder_flex_l=arms, shoulder_flex_r=arms)
        for dof in m.dofs:
            times, values = keys[dof]
            np.testing.assert_allclose(times[:, k], lead, rtol=1e-6)
            np.testing.assert_allclose(values[:, k], want.get(dof, np.zeros(n)), rtol=0, atol=5e-5,
                                       err_msg=f"{dof}, key {k}")


def test_stand_ups_first_tick_keeps_the_pose_it_starts_from(lib, ch):
    """stand_up's record at t = 0: the hips' height above the ankles, the pelvis' pitch, spine_flex
    and shoulder_flex_l; then leaning (not yet rising), or, where the CoM is over the feet at
    once (these humanoids stand), rising from t = 0 with no lean."""
    from warpanim.dynamics import forward_kinematics
    from warpanim.kernels import seat as K
    m, n = lib["stand_up"], 8
    rng = np.random.default_rng(10)
    crowd = ch.with_variants(body_scale=rng.uniform(0.85, 1.15, n))
    state, q, qd = _seat_state(crowd, rng, m, np.zeros(n), np.zeros((n, 6)))
    m.keys(np.zeros(n), state, {p.name: np.full(n, p.default) for p in m.params})
    x = forward_kinematics(crowd, q)
    feet = [crowd.body_names.index(f"foot_{k}") for k in "lr"]
    fx = np.stack([1 - 2 * (q[:, 5] ** 2 + q[:, 6] ** 2), 2 * (q[:, 4] * q[:, 5] + q[:, 3] * q[:, 6]),
                   2 * (q[:, 4] * q[:, 6] - q[:, 3] * q[:, 5])], 1)  # the pelvis' forward axis
    adr = crowd.qpos_column
    want = np.stack([x[:, crowd.body_names.index("pelvis"), 2] - x[:, feet, 2].mean(1), np.arcsin(-fx[:, 2]),
                     q[:, adr("spine_flex")], q[:, adr("shoulder_flex_l")]], 1)
    record = state.kept("record")
    np.testing.assert_allclose(record[:, :4], want, rtol=1e-6, atol=2e-6)
    assert all(tuple(r) in ((K.LEANING, 1e9), (0.0, 0.0)) for r in record[:, 4:]), record[:, 4:]


SEAT_GAP = 0.12  # m at body scale 1: the seat's front edge behind the ankles in the tests (docs/motions-log.md)


def _seated_crowd(scales, device, gap=SEAT_GAP):
    """Humanoids of body scales ``scales`` set down at rest, each with its ankles ``gap`` times
    its scale in front of a seat 0.44 m high (its front edge at x = -0.1 m; gap None: the heels
    0.25 m in front of it, where the keyed sit_down was made to sit), and the Simulation."""
    from warpanim.dynamics import set_down
    from warpanim.simulation import ContactParams
    n = len(scales)
    crowd = wa.load_character("humanoid").with_variants(body_scale=scales)
    sim = wa.Simulation(crowd, n, device=device, contact=ContactParams(boxes=[((-0.35, 0.0, 0.22), (0.25, 0.3, 0.22))]))
    q = crowd.rest_pose()
    q[:, 0] += 0.2 if gap is None else gap * np.asarray(scales) - 0.1
    sim.set_state(set_down(crowd, q, 5e-4), np.zeros((n, crowd.nv)))
    return crowd, sim


def test_sit_down_and_stand_up_seat_humanoids_and_stand_them_up_where_their_keyed_versions_do_not(lib, device):
    """4 humanoids of body scale 0.85 to 1.15 in front of a seat stand 0.5 s, sit_down, stand_up
    and stand 2 s: with the balanced movements (motions/seat.py) all 4 sat (the seat group
    touched, the upper body never) and end upright with no condition failed; with the keyed
    versions they replace (benchmarks/keyed/), on the seat placed where those were made to sit,
    none gets up."""
    from warpanim.scheduler import DONE
    keyed = pathlib.Path(__file__).parents[1] / "benchmarks" / "keyed"
    runs = {"balanced": (lib["sit_down"], lib["stand_up"]),
            "keyed": tuple(wa.load_movement(keyed / f"{k}.toml") for k in ("sit_down", "stand_up"))}
    up = {}
    for kind, (sit, rise) in runs.items():
        crowd, sim = _seated_crowd(np.linspace(0.85, 1.15, 4), device, SEAT_GAP if kind == "balanced" else None)
        sched = wa.Scheduler(sim, CompoundMovement("sit_stand", [[lib["stand"], sit, rise, lib["stand"]]]),
                             params={"stand.time": 0.5, "stand#2.time": 2.0}, tick=0.01)
        sat = np.zeros(4, bool)
        while sched.running.any():
            sched.run(duration=0.05)
            sat |= sim.support[:, crowd.support_group("seat")].any(1)
        up[kind] = int((sat & (sim.q[:, 2] > 0.75 * crowd.body_scale) & (np.asarray(sched.status) == DONE)).sum())
    assert up == {"balanced": 4, "keyed": 0}, up


def test_a_stand_up_that_cannot_get_up_ends_failed_and_says_why(lib, ch, device):
    """Lying on the ground meets stand_up's initial condition (the seat group touches); from there
    it does not get up, and it ends failed on its intermediate condition (the upper body touches,
    or not up within 3 times its duration) rather than running on."""
    from warpanim.scheduler import FAILED
    sim = wa.Simulation(ch, 1, device=device)
    sim.step(20)
    sched = wa.Scheduler(sim, CompoundMovement("fall_rise", [[lib["collapse"], lib["stand_up"]]]), tick=0.01)
    sched.run(duration=3 * float(lib["collapse"].env()["duration"][0] + lib["stand_up"].env()["duration"][0]))
    why = sched.why(0)
    assert sched.status[0] == FAILED and "'stand_up': intermediate condition" in why, why


def _jump_then_stand(lib, device, movement, scale, before=0.0, params=None):
    """Humanoids of body scale ``scale`` [n], set down at rest, run ``movement`` (after
    ``before`` s of stand, if any) then 1 s of stand: whether each ended with no condition
    failed, its time with both feet off the ground (s), how far its pelvis rose above standing
    (m), and its pelvis' height at the end over its start."""
    from warpanim.dynamics import set_down
    from warpanim.scheduler import DONE
    n = len(scale)
    ch = wa.load_character("humanoid").with_variants(body_scale=scale)
    sim = wa.Simulation(ch, n, device=device)
    sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((n, ch.nv)))
    z0 = sim.q[:, 2].copy()
    parts = [lib["stand"]] * (before > 0) + [lib[movement], lib["stand"]]
    times = {"stand.time": before, "stand#2.time": 1.0} if before > 0 else {"stand.time": 1.0}
    sched = wa.Scheduler(sim, CompoundMovement("then_stand", [parts]), params=times | (params or {}), tick=0.01)
    air, top, feet = np.zeros(n), z0.copy(), ch.support_group("feet")
    while sched.running.any():
        sched.run(duration=0.01)
        air += 0.01 * ~sim.support[:, feet].any(1)
        top = np.maximum(top, sim.q[:, 2])
    done = np.array(sched.status) == DONE
    assert done.all(), [sched.why(i) for i in range(n)]
    return air, top - z0, sim.q[:, 2] / z0


def test_jump_leaves_the_ground_lands_and_stands(lib, device):
    """Humanoids of body scale 0.85 to 1.15 jump at the defaults (the feedback jump, its times
    made similar to body scale 1), then stand 1 s: each has both feet off the ground for at
    least 50 ms, its pelvis rises at least 3 cm above standing, and it ends upright with no
    condition failed. (With the times as given, similar 0, those of scale 1.1 and 1.15 fall.)"""
    air, rise, end = _jump_then_stand(lib, device, "jump", np.array([0.85, 0.9, 1.0, 1.1, 1.15]))
    assert np.all(air >= 0.05) and np.all(rise >= 0.03), (air, rise)
    assert np.all(end > 0.95)


def test_jump_twice_jumps_twice_and_stands_across_body_scales(lib, device):
    """jump_twice (two jumps, a 0.3 s stand between them), then 1 s of stand, for humanoids of
    body scale 0.85 to 1.15: each ends with no condition failed, upright, after at least 0.1 s
    in all with both feet off the ground (what two flights of 50 ms give). (The body of scale
    1.099 took off from its second jump moving back, and fell back after that landing while the
    landing's balance damped the CoM's velocity by kd, 0.1 s, as land_kd 0.1 still does.)"""
    air, _, end = _jump_then_stand(lib, device, "jump_twice", np.array([0.85, 0.95, 1.05, 1.099, 1.15]))
    assert np.all(air >= 0.1), air
    assert np.all(end > 0.95)


def test_jump_twice_after_stand_lands_the_heavy_bodies(lib, device):
    """After 1 s of stand, jump_twice for bodies of scale 1.07 to 1.13 that fell backward after
    the second landing with a single jump's land_kd (0.15 s: all 4; of 256 humanoids of
    scale 0.85 to 1.15, 10 fell, all above 1.06): with the compound's 0.3 s each flies both
    jumps and ends upright with no condition failed."""
    scale = np.array([1.0703731454227643, 1.0989660622822937, 1.113544055399876, 1.1264282386101345])
    air, _, end = _jump_then_stand(lib, device, "jump_twice", scale, before=1.0)
    assert np.all(air >= 0.1), air
    assert np.all(end > 0.95), end


def test_walk_steps_walks_scaled_humanoids_straight_and_ends_standing(lib, device):
    """Two humanoids of body scale 0.9 and 1.1 walk six steps of 0.25 m (stride 0.5 m, the gait
    made similar to scale 1 for each) with the library's walk_steps (walk, then stand): both
    finish with no condition failed, standing, five steps ahead (the last one closes beside the
    other foot), on their line and facing where they set out. Their arms swing against the legs:
    each shoulder's flexion follows the other hip's flexion less its own."""
    from warpanim.dynamics import set_down
    from warpanim.rotations import heading
    from warpanim.scheduler import DONE
    ch = wa.load_character("humanoid").with_variants(body_scale=[0.9, 1.1])
    sim = wa.Simulation(ch, 2, device=device)
    sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((2, ch.nv)))
    sched = wa.Scheduler(sim, lib["walk_steps"], params={"steps": 6, "stride": 0.5, "step": 0.55}, tick=0.01)
    adr = {d: ch.qpos_column(d) for d in ("hip_flex_l", "hip_flex_r", "shoulder_flex_l")}
    seen = []
    while sched.running.any():
        sched.run(duration=0.05)
        seen.append(sim.q[:, list(adr.values())])
    assert list(sched.status) == [DONE, DONE], [sched.why(i) for i in range(2)]
    seen = np.array(seen)  # [frames, 2, 3]
    for i in range(2):
        legs, arm = seen[:, i, 1] - seen[:, i, 0], seen[:, i, 2]
        assert np.corrcoef(legs, arm)[0, 1] > 0.8 and np.ptp(arm) > 0.3, (np.corrcoef(legs, arm)[0, 1], np.ptp(arm))
    q = sim.q
    assert np.all(q[:, 2] > 0.97 * ch.rest_pose()[:, 2])  # standing straight again
    assert np.all(np.abs(q[:, 0] - 5 * 0.25) < 0.15), q[:, 0]
    assert np.all(np.abs(q[:, 1]) < 0.1) and np.all(np.abs(heading(q[:, 3:7])) < 0.1)


def test_a_walk_after_stand_starts_from_the_pose_stand_left(lib, device):
    """Humanoids of body scale 0.9 to 1.1 stand for 1 s (the CoM over the middle of the feet, not
    over the ankles as in the rest pose the walk's plans start from), then walk six steps of
    0.25 m with walk_steps: the walk eases its keys from the pose it starts in into the plan
    (its parameter `ease`, 1.5 s), and every one finishes with no condition failed, standing, five
    steps ahead. (Keyed straight from the plan, 5 of 32 such walks stayed up.)"""
    from warpanim.dynamics import set_down
    from warpanim.scheduler import DONE
    ch = wa.load_character("humanoid").with_variants(body_scale=[0.9, 0.97, 1.03, 1.1])
    sim = wa.Simulation(ch, 4, device=device)
    sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((4, ch.nv)))
    x0 = sim.q[:, 0].copy()
    sched = wa.Scheduler(sim, CompoundMovement("stand_then_walk", [[lib["stand"], lib["walk_steps"]]]),
                         params={"stand.time": 1.0, "walk_steps.steps": 6, "walk_steps.stride": 0.5,
                                 "walk_steps.step": 0.55}, tick=0.01)
    sched.run()
    assert list(sched.status) == [DONE] * 4, [sched.why(i) for i in range(4)]
    assert np.all(sim.q[:, 2] > 0.97 * ch.rest_pose()[:, 2])
    assert np.all(np.abs(sim.q[:, 0] - x0 - 5 * 0.25) < 0.15), sim.q[:, 0] - x0


@pytest.mark.parametrize("steps", [40, 41])
def test_a_long_walk_repeats_its_plans_cycle_smoothly_left_right(lib, ch, steps):
    """A walk of more steps than it plans repeats the plan's steady cycle: the swing foot
    alternates left, right, steps times in all, and at the splices the keyed poses change by no
    more than the plan's own poses do from one grid point to the next."""
    from warpanim.motions.walk import planned_steps
    from warpanim.motions.gait import DT
    walk = lib["walk"]
    r = walk.plans.get(ch, np.array([0.6]), np.array([0.55]), planned_steps(np.array([steps])))
    P = walk.plans
    t = np.arange(0.0, float(walk.duration({"steps": np.array([steps]), "step": np.array([0.55])})[0]), DT)
    plan_t, ahead, swing, share, step = _kernel_plan_time(walk, np.repeat(r, len(t)), np.full(len(t), steps), t)
    # the kernel's, in float32, against the float64 reference, but at the steps' bounds, where
    # float32 may round the step down (either side of a splice has the same pose, to the plan's step)
    want_t, want_ahead = (a[0] for a in _plan_time(P, t[None], r, np.array([steps])))
    edge = np.abs((t - P.t0[r]) / P.T[r] - np.round((t - P.t0[r]) / P.T[r])) < 1e-4
    assert edge.mean() < 0.02
    np.testing.assert_allclose(plan_t[~edge], want_t[~edge], atol=2e-5)
    np.testing.assert_array_equal(ahead[~edge], want_ahead[~edge])
    g = np.round(plan_t / DT).astype(int)
    assert g.max() < P.len[r[0]]
    phases = swing[np.r_[True, np.diff(swing) != 0]]
    assert list(phases[phases >= 0]) == [k % 2 for k in range(steps)]
    own = np.abs(np.diff(P.Q[r[0], :P.len[r[0]]], axis=0)).max(0)  # per DOF, rad per grid point
    walked = np.abs(np.diff(P.Q[r[0], g], axis=0)).max(0)
    assert np.all(walked <= own + 0.02), (walked - own).max()


def test_a_walks_plan_does_not_depend_on_the_plans_or_variants_made_with_it(ch):
    """Plans are made many at once on one time grid, as long as the longest plan, for the
    character at body scale 1, in threads that each make a share of them; a gait's plan is the
    same, to the last bit, whether it is made alone, beside longer ones or in threads, for a
    crowd whose first variant is scaled. Before, the finite differences at the grid's end
    differed, and their ZMP error reached 1 mrad into the poses by the pendulum's correction;
    and the plan was made for the first variant scaled back by 1 / s, off by float32's last
    bits: either way one variant's walk changed with the crowd's."""
    from warpanim.motions.walk import GaitPlans
    alone, crowd, threaded = GaitPlans(), GaitPlans(), GaitPlans()
    crowd.WORKERS, threaded.WORKERS = 1, 3  # all on one grid; one plan per thread
    a = alone.get(ch, np.array([0.7]), np.array([0.55]), np.array([10]))[0]
    scaled = ch.with_variants(body_scale=np.array([1.13, 0.9, 1.0]))
    assert scaled.unscaled() is ch and scaled.variant(2).unscaled() is ch
    gaits = np.array([0.45, 0.75, 0.7]), np.array([0.65, 0.45, 0.55]), np.array([11, 10, 10])
    for plans in (crowd, threaded):
        b = plans.get(scaled, *gaits)[2]
        assert alone.len[a] == plans.len[b]
        for k in ("Q", "vy", "cx", "ankle"):
            np.testing.assert_array_equal(getattr(alone, k)[a, :alone.len[a]], getattr(plans, k)[b, :plans.len[b]])


def test_a_walks_plan_starts_where_the_walkers_com_leads_and_joins_the_rest_poses_plan(ch):
    """A plan asked for a CoM 3 cm further ahead of the feet than the rest pose's (at body scale
    0.9: 2.7 cm) starts with its pendulum's CoM that far ahead of the rest pose's plan, at rest,
    its feet where they were (foot0 3 cm less), and its first pose leaned by GaitPlans.lean: both
    legs' hip_flex and ankle_flex turned by about -/+ the lead over the leg's length, nothing
    else. In the stride, both plans' CoM stand alike over the same feet (the pendulum's start has
    died out: within 0.5 mm from the third step on) and their poses agree within 1 mrad. The
    rest pose's own lead, and leads within LEAD_STEP / 2 of it, get the rest pose's plan, with
    no lean. (Before, every plan started from the rest pose's CoM, and a walker that `stand` left
    leaning 3 cm further forward had its clock read that lead as a lag; docs/motions-log.md.)"""
    from warpanim.motions.legs import segments
    from warpanim.motions.walk import DOFS, LEAD_STEP, GaitPlans
    plans, scaled = GaitPlans(), ch.with_variants(body_scale=np.array([0.9, 0.9, 0.9]))
    rest_lead = plans._rest(ch)[2]
    lead = 0.9 * (rest_lead + np.array([0.0, 0.3 * LEAD_STEP, 0.03]))
    r = plans.get(scaled, np.full(3, 0.54), np.full(3, 0.52), np.full(3, 8), lead)
    assert r[0] == r[1] != r[2] and r[0] == plans.get(scaled, np.full(1, 0.54), np.full(1, 0.52), np.full(1, 8))[0]
    np.testing.assert_allclose(plans.lean(ch, r[:1]), 0.0, atol=1e-6)  # the tables are float32
    np.testing.assert_allclose(plans.foot0[r[2]] - plans.foot0[r[0]], -0.03, atol=1e-9)
    lean = dict(zip(DOFS, plans.lean(ch, r[2:])[0]))
    leg = sum(segments(ch, np.zeros(1, int))[:2])[0]
    for side in "lr":
        assert abs(lean[f"hip_flex_{side}"] + 0.03 / leg) < 0.01 and abs(lean[f"ankle_flex_{side}"] - 0.03 / leg) < 0.01
        np.testing.assert_allclose(lean[f"hip_flex_{side}"], -lean[f"ankle_flex_{side}"], atol=1e-4)
    others = [v for d, v in lean.items() if not d.startswith(("hip_flex", "ankle_flex"))]
    np.testing.assert_allclose(others, 0.0, atol=1e-4)
    t0, T = plans.t0[r[0]], plans.T[r[0]]
    stride = slice(int(round((t0 + 2 * T) / 0.005)), int(round((t0 + 6 * T) / 0.005)))
    # the same place over the feet: the progress from each start, less each start's lead on the feet
    np.testing.assert_allclose(plans.cx[r[2], stride] - plans.cx[r[0], stride], -0.03, atol=5e-4)
    np.testing.assert_allclose(plans.Q[r[2], stride], plans.Q[r[0], stride], atol=1e-3)


def test_the_walks_weight_shift_moves_the_pelvis_back_by_the_coms_lead_on_the_plans(lib, ch):
    """Halfway through the weight shift before the first step, a body moving dv m/s faster
    forward than another (the same pose, the same place: the walk's clock, which follows the
    CoM's place, the same) gets both legs' hip_flex keyed x more and ankle_flex x less, x =
    FORE_KD dv / (l1 + l2): the pelvis sent back, the feet flat; every other key the same. In
    the first step's swing the feedback is off: no key differs."""
    from warpanim.motions.gait import SHIFT
    from warpanim.motions.legs import segments
    from warpanim.motions.walk import FORE_KD, SETTLE
    walk, n, dv = lib["walk"], 2, 0.1
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    l1, l2, _ = segments(ch, np.zeros(1, int))
    moved = FORE_KD * dv / (l1 + l2)[0]
    for t, swing, x in ((SETTLE + 0.5 * SHIFT, -1, moved), (SETTLE + SHIFT + 0.251, 0, 0.0)):
        started, _ = _walk_started(walk, ch, params)
        q, qd = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv))
        qd[1, 0] = dv  # the whole body moves forward
        state = MovementState(ch, q, qd, None, np.full(n, t), memo=started.memo)
        keys = walk.keys(np.full(n, t), state, params)
        np.testing.assert_array_equal(state.kept("swing"), swing)
        for dof, (_, v) in keys.items():
            want = {"hip_flex_l": x, "hip_flex_r": x, "ankle_flex_l": -x, "ankle_flex_r": -x}.get(dof, 0.0)
            np.testing.assert_allclose(v[1] - v[0], want, rtol=1e-4, atol=2e-6, err_msg=f"{dof} at {t} s")


def test_a_walkers_motion_does_not_depend_on_its_place_in_the_crowd(lib):
    """Two walkers of the capability benchmark's gaits (body scales 1.068 and 1.109, walking 30
    m), simulated in either order, move the same to the last bit. Before, their walk plans were
    made for the first variant scaled back to scale 1 (x s / s, off in its last bits), and the
    order changed q by 3e-7 within 0.1 s, which a walk's sensitivity grew to a fall in one order
    and none in the other."""
    from warpanim.dynamics import set_down
    from warpanim.motions.walk import GaitPlans
    gaits = np.array([[0.7342276866001097, 0.49227968956641294, 1.0676523060418714, 84],
                      [0.7620010283272518, 0.5287450426735472, 1.108503770845874, 81]])  # stride, step, scale, steps

    def walked(order):
        lib["walk"].plans = GaitPlans()  # planned afresh, for this crowd
        stride, step, scale, steps = gaits[order].T
        ch = wa.load_character("humanoid").with_variants(body_scale=scale)
        sim = wa.Simulation(ch, 2, device="cpu")
        sim.set_state(set_down(ch, ch.rest_pose(), 5e-4), np.zeros((2, ch.nv)))
        sched = wa.Scheduler(sim, lib["walk_steps"], params={"steps": steps.astype(int), "stride": stride, "step": step},
                             tick=0.01)
        sched.run(duration=0.1)
        return sim.q[np.argsort(order)]
    np.testing.assert_array_equal(walked([0, 1]), walked([1, 0]))


def _plan_time(P, u, r, steps):
    """A float64 reference of kernels/walk.py's plan_time: plan times [n, K] for walk times u
    [n, K] (s since the start, at the plan's scale) of instances on plans r [n] of GaitPlans P
    walking ``steps`` [n]: steps past the plan's CYCLE repeat its two steps there; and how many
    steps the walk is ahead of the plan's poses there [n, K]."""
    from warpanim.kernels.walk import CYCLE, TAIL
    t0, T, N = P.t0[r, None], P.T[r, None], P.N[r, None]
    S = np.asarray(steps)[:, None]
    k = np.floor((u - t0) / T)
    tau = u - t0 - k * T
    repeat = (S > N) & (k >= CYCLE + 2) & (k < S - TAIL)
    pk = np.where(repeat, CYCLE + k % 2, np.where(k >= S - TAIL, k - (S - N), k))
    plan_t = np.where(k < 0, u, np.where(k >= S, t0 + N * T + (u - t0 - S * T), t0 + pk * T + tau))
    return plan_t, np.where(k < 0, 0, np.where(k >= S, S - N, k - pk))


def _swing(P, r, plan_t):
    """A float64 reference of kernels/walk.py's swing_at: at plan times plan_t [n] of plans r
    [n], the swing foot [n] (0 left, 1 right, -1 none), the share of the single support gone
    [n], and the plan's step under way [n] (-1 before the first)."""
    k = np.floor((plan_t - P.t0[r]) / P.T[r])
    tau = plan_t - P.t0[r] - k * P.T[r]
    single = (k >= 0) & (k < P.N[r]) & (tau < P.Tss[r])
    return np.where(single, k % 2, -1).astype(int), np.clip(tau / P.Tss[r], 0.0, 1.0), k


@wp.kernel
def _plan_time_kernel(P: walk_kernels.WalkPlans, r: wp.array(dtype=int), steps: wp.array(dtype=int),
                      u: wp.array(dtype=float), plan_t: wp.array(dtype=float), ahead: wp.array(dtype=int),
                      swing: wp.array(dtype=int), share: wp.array(dtype=float), step: wp.array(dtype=int)):
    """kernels/walk.py's plan_time at walk times u [n] of plans r [n] walking ``steps`` [n], and
    its swing_at there."""
    i = wp.tid()
    t, a = walk_kernels.plan_time(P, r[i], steps[i], u[i])
    plan_t[i] = t
    ahead[i] = a
    f, s, k = walk_kernels.swing_at(P, r[i], t)
    swing[i] = f
    share[i] = s
    step[i] = k


def _kernel_plan_time(walk, r, steps, u):
    """_plan_time_kernel's outputs (numpy [n]) on the CPU."""
    n = len(u)
    f = lambda v, dtype=float: wp.array(np.asarray(v, np.int32 if dtype is int else np.float32), dtype=dtype,  # noqa: E731
                                        device="cpu")
    out = [wp.empty(n, dtype=d, device="cpu") for d in (float, int, int, float, int)]
    wp.launch(_plan_time_kernel, dim=n, device="cpu", inputs=[walk.plans.tables("cpu"), f(r, int), f(steps, int), f(u),
                                                              *out])
    return [a.numpy() for a in out]


def _walk_started(walk, ch, params):
    """The state of ``walk`` started at t = 0 on instances standing still at the rest pose (one
    per row of params), and the time t [n] (s) about half through its first step's single support
    (0.495 s at the default step), at which, the body not having moved, the walk's clock is t."""
    from warpanim.motions.gait import SHIFT
    from warpanim.motions.walk import SETTLE
    n = len(params["steps"])
    state = MovementState(ch, np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv)), None, np.zeros(n))
    walk.keys(np.zeros(n), state, params)
    return state, np.full(n, SETTLE + SHIFT + 0.251)


def _keyed_swing_ankle(walk, ch, q, qd, params, started, t):
    """The left (swing) ankle's position from the left hip joint [n, 3] (m, world) of poses q
    [n, nq] moving at qd [n, nv] with the left leg at the walk's keys for its first lead time,
    and the plan's own [n, 4] there (the ankle from the hip with the pelvis upright, and its
    height above the ground)."""
    from warpanim.dynamics import forward_kinematics
    from warpanim.motions.gait import DT
    from warpanim.motions.walk import LEADS
    state = MovementState(ch, q, qd, None, t, memo=started.memo)
    keys = walk.keys(t, state, params)
    np.testing.assert_array_equal(state.kept("swing"), 0)
    posed = q.copy()
    for j in ("hip_flex", "hip_abd", "hip_rot", "knee_flex", "knee_rot", "ankle_flex", "ankle_inv"):
        posed[:, ch.qpos_column(f"{j}_l")] = keys[f"{j}_l"][1][:, 0]
    x = forward_kinematics(ch, posed).astype(float)
    r = started.kept("plan")
    clock = state.kept("clock")  # the walk's own
    g = np.round(_plan_time(walk.plans, (clock + LEADS[0])[:, None], r, params["steps"].astype(int))[0][:, 0] / DT).astype(int)
    return x[:, ch.body_names.index("foot_l"), :3] - x[:, ch.body_names.index("thigh_l"), :3], walk.plans.ankle[r, g, 0]


def test_the_walks_swing_ankle_goes_where_the_plan_puts_it_in_the_world_for_a_tilted_pelvis(lib, ch):
    """Mid-swing of the first step (the left foot's), the left leg's keys put the ankle where the
    plan puts it from the hip, at the plan's height above the ground, in the world for a pelvis
    upright or rolled by 0.1 rad, and turned by half the pelvis' pitch (SWING_PITCH) for one
    pitched by 0.1 rad (each standing at the rest pose, its hips higher than the plan's; the CoM
    on the plan's sideways velocity, so that foot placement adds nothing)."""
    from warpanim.motions.gait import DT
    walk, n = lib["walk"], 3
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    started, t = _walk_started(walk, ch, params)
    q, qd, r = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv)), started.kept("plan")
    q[1, 3:7] = [np.cos(0.05), np.sin(0.05), 0.0, 0.0]
    q[2, 3:7] = [np.cos(0.05), 0.0, np.sin(0.05), 0.0]
    ticked = MovementState(ch, q, qd, None, t, memo=started.memo)
    walk.keys(t, ticked, params)  # for the clock (a pitched pelvis puts the CoM ahead, the clock with it)
    plan_t = _plan_time(walk.plans, ticked.kept("clock")[:, None], r, params["steps"].astype(int))[0][:, 0]
    qd[:, 1] = walk.plans.vy[r, np.round(plan_t / DT).astype(int)]
    ankle, plan = _keyed_swing_ankle(walk, ch, q, qd, params, started, t)  # at the same time, the same clock
    from warpanim.dynamics import forward_kinematics
    hip_z = forward_kinematics(ch, q).astype(float)[:, ch.body_names.index("thigh_l"), 2]
    from warpanim.motions.walk import SWING_PITCH
    assert np.all(hip_z - plan[:, 3] > -plan[:, 2] + 0.01)  # the hips stand higher than the plan's
    want = np.stack([plan[:, 0], plan[:, 1], plan[:, 3] - hip_z], 1)
    a = SWING_PITCH * 0.1  # about +Y, the pitched row's turn left in the world
    x, z = want[2, 0], want[2, 2]
    want[2, 0], want[2, 2] = x * np.cos(a) + z * np.sin(a), -x * np.sin(a) + z * np.cos(a)
    np.testing.assert_allclose(ankle, want, atol=2e-5)


def test_the_walks_foot_placement_steepens_beyond_a_sideways_velocity_error_of_recover_from(lib, ch):
    """Mid-swing of the first step, a CoM moving sideways by d m/s off the plan's velocity gets
    the swing (left) ankle keyed u (kf d + recover sign(d) max(|d| - RECOVER_FROM, 0)) m farther
    left (world, the walk facing +X) than that of a body on the plan's velocity, u the share of
    the single support gone, and nowhere else; toward the stance foot (right) at most u
    CROSS_MAX m."""
    from warpanim.motions.gait import DT
    from warpanim.motions.walk import CROSS_MAX, RECOVER_FROM
    walk, d = lib["walk"], np.array([0.0, 0.05, 0.25, -0.4])
    n = len(d)
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    started, t = _walk_started(walk, ch, params)
    q, r = np.repeat(ch.rest_pose(), n, 0), started.kept("plan")
    plan_t = _plan_time(walk.plans, t[:, None], r, params["steps"].astype(int))[0][:, 0]
    swing, u, _ = _swing(walk.plans, r, plan_t)
    qd = np.zeros((n, ch.nv))
    qd[:, 1] = walk.plans.vy[r, np.round(plan_t / DT).astype(int)] + d  # the root's, so the CoM's too
    ankle, _ = _keyed_swing_ankle(walk, ch, q, qd, params, started, t)
    np.testing.assert_array_equal(swing, 0)
    assert 0.3 < u[0] < 0.7
    assert (params["kf"][0], params["recover"][0], RECOVER_FROM, CROSS_MAX) == (0.39, 0.78, 0.1, 0.08)  # the defaults
    # 0.39 x 0.05; 0.39 x 0.25 + 0.78 x 0.15; -(0.39 x 0.4 + 0.78 x 0.3) = -0.39, held to -0.08; m per unit of u
    place = u[1:] * np.array([0.0195, 0.2145, -0.08])
    np.testing.assert_allclose(ankle[1:] - ankle[0], np.stack([0 * place, place, 0 * place], 1), atol=2e-5)


def test_a_swing_legs_sideways_correction_decays_after_its_swing_instead_of_vanishing(lib, ch):
    """Late in the first step's swing, a CoM moving sideways 0.25 m/s off the plan's velocity
    gets the swing (left) leg's keys corrected; 50 ms later, in the double support, with both
    bodies alike again, its hip_abd and ankle_inv keys still differ by that correction times
    exp(-0.05 / SWING_HOLD), and its other joints' not at all (before, the correction ended with
    the swing, and the keys jumped back at the touch-down). To the keys' float32 resolution (they
    are made in a kernel, kernels/walk.py, as the spline fit reads them): 1e-7 rad."""
    from warpanim.motions.legs import JOINTS
    from warpanim.motions.walk import SWING_HOLD
    walk, n = lib["walk"], 2
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    started, t = _walk_started(walk, ch, params)
    q, qd = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv))
    walk.keys(t, MovementState(ch, q, qd, None, t, memo=started.memo), params)  # mid-swing, clock t
    qd[1, 1] = 0.25
    diff = []
    for t, swing in ((1.6, 0), (1.65, -1)):  # the body at rest, the clock trails: 1.376 and 1.401 s
        state = MovementState(ch, q, qd, None, np.full(n, t), memo=started.memo)
        keys = walk.keys(np.full(n, t), state, params)
        np.testing.assert_array_equal(state.kept("swing"), swing)
        diff.append(np.array([keys[f"{j}_l"][1][1] - keys[f"{j}_l"][1][0] for j in JOINTS]))
        qd[1, 1] = 0.0
    assert np.abs(diff[0][1]).min() > 0.02  # hip_abd: the foot placed farther left
    held = np.isin(JOINTS, ("hip_abd", "ankle_inv"))[:, None]
    np.testing.assert_allclose(diff[1], np.where(held, diff[0] * np.exp(-0.05 / SWING_HOLD), 0.0), rtol=0, atol=1e-7)


def test_the_walks_weight_shift_follows_the_plans_com_place_from_the_right_foot(lib, ch):
    """Halfway through the weight shift before the first step, a body whose CoM is de m further
    left of its right foot than another's (the spine bent sideways; the feet where they were)
    and moves dv m/s faster to the left gets both legs' hip_abd and ankle_inv keyed as if the
    pelvis were sent (SHIFT_KP de + SHIFT_KD dv) m back to the right: the left leg's by +x, the
    right's by -x, x that over l1 + l2; every other key the same. (Before, the shift was played
    from the plan with no feedback at all, and a stance 1.7 cm narrower than the rest pose's left
    28 % of walkers up; docs/motions-log.md.)"""
    from warpanim.dynamics import forward_kinematics
    from warpanim.motions.gait import SHIFT
    from warpanim.motions.legs import centre_of_mass, segments
    from warpanim.motions.walk import SETTLE, SHIFT_KD, SHIFT_KP
    walk, n = lib["walk"], 2
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    started, _ = _walk_started(walk, ch, params)
    t = np.full(n, SETTLE + 0.5 * SHIFT)
    q, qd = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv))
    q[1, ch.qpos_column("spine_bend")] = -0.1  # the trunk leans left
    qd[1, 1] = 0.05  # and the whole body moves left
    state = MovementState(ch, q, qd, None, t, memo=started.memo)
    keys = walk.keys(t, state, params)
    np.testing.assert_array_equal(state.kept("swing"), -1)  # before the first step
    x = forward_kinematics(ch, q).astype(float)
    de = np.diff(centre_of_mass(ch, x, np.zeros(n, int))[:, 1])[0]
    assert de > 0.005
    l1, l2, _ = segments(ch, np.zeros(1, int))
    moved = (SHIFT_KP * de + SHIFT_KD * 0.05) / (l1 + l2)[0]
    for dof, (_, v) in keys.items():
        want = {"hip_abd_l": moved, "ankle_inv_l": moved, "hip_abd_r": -moved, "ankle_inv_r": -moved}.get(dof, 0.0)
        np.testing.assert_allclose(v[1] - v[0], want, rtol=1e-4, atol=2e-6, err_msg=dof)


def test_the_walk_starts_its_shift_where_the_com_starts_and_keeps_a_stances_sideways_offset(lib, ch):
    """Two walkers, one started from the rest pose and one from a stance 3.4 cm narrower and
    leaning (the left hip and ankle adducted by 0.03 rad, the right's by 0.01: a width part of
    -0.02 rad, the legs' mean, and a lean part of -/+0.01, each leg's difference from it), then
    shown the same body (the rest pose, at rest):
    - halfway through the weight shift, the second one's hip_abd and ankle_inv keys differ by the
      width part (held whole: no leg has swung), by the lean part times the share of the start's
      offset still in the keys, 1 - smoothstep((t + lead) / ease), and by the shift's feedback for
      its plan scaled about its end, the pelvis sent (SHIFT_KP (shift - end) + SHIFT_KD vy) (1 -
      ratio) m further toward the right foot (the left leg's keys by +that / (l1 + l2), the
      right's by -), ratio = (e0 - end) / (shift(0) - end), e0 the CoM's sideways place from the
      right foot at the start, each from the plan's rows and the start poses in float64; every
      other key the same;
    - halfway through the first swing (the left leg's), the stance leg's keys differ by the whole
      width part and the swing leg's by it times 1 - smoothstep(u), u the share of the single
      support gone at each key's time; the lean part as above. (Before, the whole offset was
      eased out over `ease` with both feet down, the unloading foot slid, and 8 % of 64 walked
      from a stance 3.4 cm narrower; then the whole sideways offset was held until the first
      swings, and 85.9 % of 256 walked after a turn, against 93.4 % with its lean part eased;
      docs/motions-log.md, "Walking from a narrow stance", "Walking after a turn: the stance's lean
      eased".)"""
    from warpanim.dynamics import forward_kinematics
    from warpanim.motions.gait import DS, SHIFT
    from warpanim.motions.legs import centre_of_mass, segments
    from warpanim.motions.walk import LEADS, SETTLE, SHIFT_KD, SHIFT_KP, planned_steps
    walk, n, by = lib["walk"], 2, {"l": -0.03, "r": -0.01}
    width = 0.5 * (by["l"] + by["r"])
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    q0 = np.repeat(ch.rest_pose(), n, 0)
    for dof in ("hip_abd", "ankle_inv"):
        for side in "lr":
            q0[1, ch.qpos_column(f"{dof}_{side}")] += by[side]
    x0 = forward_kinematics(ch, q0).astype(float)
    e0 = centre_of_mass(ch, x0, np.zeros(n, int))[:, 1] - x0[:, ch.body_names.index("foot_r"), 1]
    r = walk.plans.get(ch, params["stride"], params["step"], planned_steps(params["steps"].astype(int)))[0]
    plans = walk.plans
    shift, vy, grid = plans.shift[r].astype(float), plans.vy[r].astype(float), lambda t: int(round(t / 0.005))
    end = shift[grid(plans.t0[r])]
    ratio = np.clip((e0 - end) / (shift[0] - end), 0.25, 4.0)
    assert ratio[1] < 0.9  # the narrow stance starts nearer its end
    l1, l2, _ = segments(ch, np.zeros(1, int))
    rest, still = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv))
    t_shift, t_swing = SETTLE + 0.5 * SHIFT, SETTLE + SHIFT + 0.251
    for t in (t_shift, t_swing):
        state = MovementState(ch, q0, np.zeros((n, ch.nv)), None, np.zeros(n))
        walk.keys(np.zeros(n), state, params)
        state = MovementState(ch, rest, still, None, np.full(n, t), memo=state.memo)
        keys = walk.keys(np.full(n, t), state, params)
        share = 1.0 - _smooth((t + LEADS) / params["ease"][0])
        lean = {side: share * (by[side] - width) for side in "lr"}
        if t == t_shift:
            np.testing.assert_array_equal(state.kept("swing"), -1)
            g = grid(t)
            fb = (SHIFT_KP * (shift[g] - end) + SHIFT_KD * vy[g]) * (ratio[0] - ratio[1]) / (l1 + l2)[0]
            held = {"l": width + fb, "r": width - fb}
        else:
            np.testing.assert_array_equal(state.kept("swing"), 0)
            u = np.clip((t + LEADS - plans.t0[r]) / ((1 - DS) * params["step"][0]), 0.0, 1.0)
            held = {"l": width * (1.0 - _smooth(u)), "r": width}
        assert np.abs(lean["l"]).max() > 1e-3  # the lean part is still being eased out
        want = {f"{dof}_{side}": held[side] + lean[side] for dof in ("hip_abd", "ankle_inv") for side in "lr"}
        for dof, (_, v) in keys.items():
            np.testing.assert_allclose(v[1] - v[0], want.get(dof, 0.0), rtol=1e-4, atol=2e-6, err_msg=f"{dof} at {t} s")


def test_the_walks_stance_hip_gives_way_to_sway_times_the_pelvis_roll_in_single_support(lib, ch):
    """Mid-swing of the first step (the left foot's), a pelvis rolled left side up by 0.05 rad
    and rolling on at 0.4 rad/s gets the stance (right) hip_abd keyed sway (0.05 + 0.4 L) rad
    more abducted at each lead L than with sway 0, and every other key the same; in the double
    support after the swing, no key differs."""
    from warpanim.motions.walk import LEADS
    walk, n = lib["walk"], 2
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    params["sway"][1] = 0.0
    started, t = _walk_started(walk, ch, params)
    q, qd = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv))
    q[:, 3:7] = [np.cos(0.025), np.sin(0.025), 0.0, 0.0]  # 0.05 rad about +X: the left side up
    qd[:, 3] = 0.4  # rad/s about the pelvis' X, the world's too
    for t, swing in ((t, 0), (1.6, 0), (1.65, -1)):  # as above: the body at rest, the clock trails
        state = MovementState(ch, q, qd, None, t, memo=started.memo)
        keys = walk.keys(t, state, params)
        np.testing.assert_array_equal(state.kept("swing"), swing)
        for dof, (_, v) in keys.items():
            want = params["sway"][0] * (0.05 + 0.4 * LEADS) if dof == "hip_abd_r" and swing == 0 else 0.0
            np.testing.assert_allclose(v[0] - v[1], want, rtol=1e-6, atol=1e-12, err_msg=f"{dof} at {t} s")


def test_the_walks_arms_swing_against_the_legs_by_arms_times_half_the_hip_flexions_difference(lib, ch):
    """Mid-swing of the first step, each shoulder_flex key is ``arms`` times half the difference
    of the keyed hip flexions, against the leg of its side (left: right hip less left), at the
    same key times as the legs', times the cosine of that shoulder's abduction (none beyond 90
    deg: a raised arm, as the wave's, does not swing); arms 0 holds both shoulders at 0."""
    walk, n = lib["walk"], 3
    params = {p.name: np.full(n, p.default, float) for p in walk.params}
    params["arms"][1] = 0.0
    started, t = _walk_started(walk, ch, params)
    q, qd = np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv))
    abd = [ch.qpos_column(f"shoulder_abd_{s}") for s in "lr"]
    q[2, abd] = 0.7, 2.0  # the third walker's left arm out to the side, its right raised
    keys = walk.keys(t, MovementState(ch, q, qd, None, t, memo=started.memo), params)
    (T, left), (_, right), (Th, hl), (_, hr) = (keys[d] for d in ("shoulder_flex_l", "shoulder_flex_r", "hip_flex_l",
                                                                  "hip_flex_r"))
    np.testing.assert_array_equal(T, Th)
    assert np.abs(hr - hl)[[0, 2]].min() > 0.05  # the legs apart mid-swing
    swing = 0.5 * params["arms"][:, None] * (hr - hl)
    np.testing.assert_allclose(left, swing * [[1.0], [1.0], [np.cos(0.7)]], rtol=1e-5)
    np.testing.assert_allclose(right[:2], -left[:2], rtol=1e-6)
    np.testing.assert_array_equal(left[1], 0.0)
    np.testing.assert_array_equal(right[2], 0.0)


def test_the_walks_clock_slows_while_the_body_trails_its_plan(lib, ch):
    """The walk's tick (kernels/walk.py, walk_tick_kernel) advances the walk's own clock at 1 - lag / CLOCK_TAU, within [0.5, 1.5], lag
    the time by which the CoM's progress trails the plan's at the clock, both taken from the
    stance foot; at twice the rate after the plan's last step; never more than MAX_LEAD ahead of
    the movement's time nor MAX_LAG behind it."""
    from warpanim.dynamics import forward_kinematics
    from warpanim.motions.gait import DT
    from warpanim.motions.walk import CLOCK_TAU, FOOTING_TAU, MAX_LAG, MAX_LEAD
    walk, n = lib["walk"], 7
    state = MovementState(ch, np.repeat(ch.rest_pose(), n, 0), np.zeros((n, ch.nv)), None, np.zeros(n))
    walk.keys(np.zeros(n), state, {p.name: np.full(n, p.default, float) for p in walk.params})  # started
    r, P = state.kept("plan"), walk.plans
    assert np.all(state.kept("steps") == 8) and np.all(state.kept("scale") == 1)
    t_last, t = 2.0, 2.01  # s: the last tick, this one
    clock = np.array([1.7, 1.7, 1.7, 1.7, 1.35, 1.7, 1.7])  # s, in single support
    clock[3] = P.t0[r[3]] + 8 * 0.55 + 0.1  # past the plan's last step
    clock[5] = t + MAX_LEAD - 0.001  # just behind its lead's bound
    swing, _, _ = _swing(walk.plans, r, clock)
    assert list(swing) == [1, 1, 1, -1, 0, 0, 1]  # 0: the left foot swings (steps 0, 2), 1: the right one
    behind = np.array([0.05, -0.1, 1.0, 0.0, 0.0, -0.5, 0.1])  # s: the CoM behind the plan's, from the start
    # s: the stance foot's lead on the plan's footfall as kept, and as it is now; one 0.05 s short of
    # it makes a CoM 0.1 s behind the plan's only 0.05 s behind from the foot; the kept lead
    # follows the foot's at 1 / FOOTING_TAU per s, in single support only
    kept = np.array([0, 0, 0, 0.02, 0, 0, -0.05])
    now = np.array([0.04, 0, 0, 0.03, 0, 0, -0.05])
    lead = kept + np.where(swing >= 0, 0.01 / FOOTING_TAU, 0) * (now - kept)
    planned = P.cx[r, np.round(clock / DT).astype(int)]
    com = np.stack([planned - behind * P.half[r] / P.T[r], np.zeros(n)], 1)  # the walk heading +x, scale 1
    x = np.repeat(forward_kinematics(ch, ch.rest_pose()).astype(float), n, 0)
    k = np.floor((clock - P.t0[r]) / P.T[r])  # the step under way: its stance foot ``now`` beyond the plan's
    for side in "lr":
        x[:, ch.body_names.index(f"foot_{side}"), 0] = P.foot0[r] + k * P.half[r] + now * P.half[r] / P.T[r]
    for name, value in (("origin", np.zeros((n, 2))), ("goal", np.zeros(n)), ("clock", clock),
                        ("ticked", np.full(n, t_last)), ("footing", kept * P.half[r] / P.T[r])):
        state.keep(name, value)
    f = lambda a: wp.array(a.astype(np.float32), dtype=float, device=state.device)  # noqa: E731
    walk._tick(f(np.full(n, t)), state, f(x), f(np.concatenate([com, np.zeros((n, 4))], 1)))
    got = state.kept("clock")
    # lag from the stance foot, behind + lead: 0.0502, -0.1, 1.0 (clipped), past the last step, 0, -0.5
    # (clipped), 0.05 s
    rate = np.array([1 - 0.0502 / CLOCK_TAU, 1 + 0.1 / CLOCK_TAU, 0.5, 2.0, 1.0, 1.5, 0.75])
    expect = np.clip(clock + 0.01 * rate, t - MAX_LAG, t + MAX_LEAD)
    assert expect[4] == t - MAX_LAG and expect[5] == t + MAX_LEAD  # the two bounds are what those rows test
    np.testing.assert_allclose(got, expect, atol=1e-6)
    np.testing.assert_allclose(state.kept("footing"), lead * P.half[r] / P.T[r], atol=1e-7)
    np.testing.assert_allclose(state.kept("ticked"), t)


def test_the_push_oracles_hooks_still_apply_to_the_walk():
    """benchmarks/push_oracle/hooks.patch (the oracle's hooks, docs/motions-log.md) applies to the
    installed walk, so the oracle's command still runs; and the copy it makes has the hooks."""
    import importlib.util
    path = pathlib.Path(__file__).parents[1] / "benchmarks" / "push_oracle" / "oracle.py"
    spec = importlib.util.spec_from_file_location("push_oracle", path)
    oracle = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(oracle)
    lib = oracle.patched_library()
    assert 'getattr(self, "oracle", None)' in (lib / "warpanim" / "motions" / "walk.py").read_text()
    assert "place_x: wp.array(dtype=float)" in (lib / "warpanim" / "kernels" / "walk.py").read_text()
