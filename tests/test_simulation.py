"""wa.Simulation: muscles, splines and re-interpolation, contact, failure isolation, determinism.

References are analytic (free fall, Hill's curves, statics) and the keys themselves; the
contact forces against the same model written on MuJoCo's kinematics (mjref.PenaltyContact).
"""

import copy

import mujoco
import numpy as np
import pytest
import warp as wp

import warpanim as wa
from mjref import PenaltyContact
from warpanim.kernels.muscles import Muscles, force_length, force_velocity_and_slope, muscle_pair, relax
from warpanim.muscles import make_muscles, muscle_table
from warpanim.splines import clamped_cubic, evaluate, from_state

ARM = """<mujoco><worldbody><body name="arm" pos="0 0 1"><joint name="shoulder" axis="0 1 0" range="-150 150"
  damping="0.1"/><geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04" mass="2"/></body></worldbody>
  <actuator><motor joint="shoulder" ctrlrange="-200 200"/></actuator></mujoco>"""
KEY_T = np.array([0.4, 0.8, 1.3, 1.7])
KEY_V = np.array([0.8, -0.5, 1.2, 0.0])


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    p = tmp_path_factory.mktemp("arm") / "arm.xml"
    p.write_text(ARM)
    return wa.load_character(p)


def _run_arm(ch, n, device, steps=2000):
    sim = wa.Simulation(ch, n, dt=1e-3, device=device)
    sim.set_keys("shoulder", KEY_T, np.tile(KEY_V, (n, 1)))
    log = {k: [] for k in ("q", "qd", "tau", "strain", "need")}
    for _ in range(steps):
        sim.step(1)
        for k in log:
            log[k].append(getattr(sim, k).copy())
    return sim, {k: np.array(v) for k, v in log.items()}


def test_strong_arm_meets_every_key(arm, device):
    # 20, 50 and 200 N m; at 20 N m the muscles fall short at times, and the re-fit from the
    # filtered p'' still meets the keys (from the actual p'' it missed them by 0.047 rad)
    ch = arm.with_variants(strength_scale=[0.1, 0.25, 1.0])
    _, log = _run_arm(ch, 3, device)
    at_keys = log["q"][np.round(KEY_T * 1000).astype(int) - 1, :, 0]  # [K, N]
    assert np.abs(at_keys - KEY_V[:, None]).max() < 3e-3


def test_weak_arm_lags_and_sags_within_its_limits(arm, device):
    ch = arm.with_variants(strength_scale=[8 / 200])  # 8 N m against 4.9 N m of gravity at rest
    sim, log = _run_arm(ch, 1, device)
    at_keys = log["q"][np.round(KEY_T * 1000).astype(int) - 1, 0, 0]
    assert np.abs(at_keys - KEY_V).max() > 0.1  # it cannot follow
    t = muscle_table(ch)
    p, v, tau, strain = log["q"][:, 0, 0], log["qd"][:, 0, 0], log["tau"][:, 0, 0], log["strain"][:, 0, 0]
    # |torque| never above StrainF * VFC plus the passive torque (analytic curves, float64)
    x = (p - t["optimum"][0]) / t["width"][0]
    fl = np.maximum(t["floor"][0], 1 - 0.5 * x * x)
    xs = np.abs(v) / t["vmax"][0]
    fv_max = np.where(xs < 1, np.maximum((1 - xs) / (1 + xs / 0.25), 1.5 - 0.5 * (1 - xs) / (1 + 7.56 * xs / 0.25)),
                      1.5)
    relax_max = 2 * t["relax_stiffness"][0, 0]  # both elastic elements, each at most its limit value
    assert np.all(np.abs(tau) <= 8 * fl * np.maximum(fv_max, 1.0) + relax_max + 1e-3)
    assert np.abs(tau).max() > 4.0  # it did pull
    # strain stays in [0, 1] and never changes faster than StrainSpd
    assert strain.min() >= 0 and strain.max() <= 1
    rate = np.abs(np.diff(strain, axis=0)) / 1e-3
    assert rate.max() <= t["rise"][0] + 1e-3
    assert strain.max() == pytest.approx(1.0)  # saturated while sagging


def test_key_past_the_range_is_held_at_its_end(arm, device):
    """A key past a joint's range asks for the range's end, at rest: the arm keyed 0.6 rad past
    150 degrees ends where the arm keyed to exactly 150 degrees does, still, not pressed past it."""
    upper = np.radians(150.0)
    sim = wa.Simulation(arm, 2, dt=1e-3, device=device)
    sim.set_keys("shoulder", [0.5], np.array([[upper + 0.6], [upper]]))
    q = []
    for _ in range(1500):
        sim.step(1)
        q.append(sim.q[:, 0].copy())
    q = np.array(q)
    np.testing.assert_allclose(q[-1, 0], q[-1, 1], atol=2e-3)
    assert np.abs(q[-1] - upper).max() < 0.01
    assert q[:, 0].max() < upper + 0.01
    assert np.abs(sim.qd[:, 0]).max() < 0.01


def _curves(ch, p, v, device):
    mu = make_muscles(ch, device)

    @wp.kernel
    def k(mu: Muscles, p: wp.array(dtype=float), v: wp.array(dtype=float),
          out: wp.array2d(dtype=float)):
        i = wp.tid()
        out[i, 0] = force_length(mu, 0, p[i])
        out[i, 1] = force_velocity_and_slope(mu, 0, v[i])[0]
        out[i, 2] = relax(mu, 0, 0, p[i], 0)
        out[i, 3] = relax(mu, 0, 0, p[i], 1)
        out[i, 4] = force_velocity_and_slope(mu, 0, v[i])[1]

    out = wp.zeros((len(p), 5), dtype=float, device=device)
    wp.launch(k, dim=len(p), inputs=[mu, wp.array(p.astype(np.float32), device=device),
                                      wp.array(v.astype(np.float32), device=device), out], device=device)
    return out.numpy()


def _pair(ch, needs, device, dt=1e-3):
    """muscle_pair for DOF 0 at rest mid-range, one needed force (N m) per step: [steps, 3] the
    force, the positive and the negative muscle's strain."""
    @wp.kernel
    def k(mu: Muscles, needs: wp.array(dtype=float), strain: wp.array3d(dtype=float),
          damp: wp.array2d(dtype=float), dt: float, out: wp.array2d(dtype=float)):
        for n in range(needs.shape[0]):
            out[n, 0] = muscle_pair(mu, 0, 0, 0, needs[n], 0.0, 0.0, strain, dt, 0, damp)
            out[n, 1] = strain[0, 0, 0]
            out[n, 2] = strain[0, 0, 1]

    out = wp.zeros((len(needs), 3), dtype=float, device=device)
    wp.launch(k, dim=1, device=device, inputs=[make_muscles(ch, device), wp.array(needs, dtype=float, device=device),
                                                wp.zeros((1, 1, 2), dtype=float, device=device),
                                                wp.zeros((1, 1), dtype=float, device=device), dt, out])
    return out.numpy()


def test_an_antagonist_brakes_an_agonist_that_relaxes_too_slowly(arm, device):
    """A muscle relaxes at its fall rate only (12.5 / s), so the antagonist brakes it: the arm's
    pair (200 N m each way) released from full force to 20 % meets the need after
    0.8 / (rise + fall) s instead of 0.8 / fall s, and the co-contraction then fades at the fall
    rate with the force on the need. Reversed to -50 %, the force passes from +100 % to -50 % at
    (rise + fall) x 200 N m per s, the old agonist fading while the new one rises: no jump."""
    t = muscle_table(arm)
    rate = (t["rise"][0] + t["fall"][0]) * 1e-3  # share of full strength per step
    n = np.arange(1, 201)
    hold = np.full(100, 200.0)
    out = _pair(arm, np.concatenate([hold, np.full(200, 40.0)]), device)
    assert out[99, 1] == 1.0 and out[99, 2] == 0.0
    np.testing.assert_allclose(out[100:, 0], np.maximum(40.0, 200.0 * (1 - n * rate)), atol=0.01)
    brake = out[100:, 2]
    assert brake.max() == pytest.approx(0.8 * t["rise"][0] * 1e-3 / rate, abs=0.02)
    assert brake[-100:].max() == 0.0 and out[-1, 1] == pytest.approx(0.2)
    out = _pair(arm, np.concatenate([hold, np.full(200, -100.0)]), device)
    np.testing.assert_allclose(out[100:, 0], np.maximum(-100.0, 200.0 * (1 - n * rate)), atol=0.01)
    assert out[-1, 1] == 0.0 and out[-1, 2] == pytest.approx(0.5)


def test_muscle_curves(arm, device):
    t = muscle_table(arm)
    vmax, lo, hi = t["vmax"][0], t["lower"][0], t["upper"][0]
    v = np.array([0.0, 0.25, 0.5, 1.0, 2.0, -0.25, -3.0]) * vmax
    c = _curves(arm, np.zeros(len(v)), v, device)
    x = v / vmax
    with np.errstate(divide="ignore", invalid="ignore"):
        hill = np.where(x >= 1, 0, np.where(x >= 0, (1 - x) / (1 + x / 0.25),
                                            1.5 - 0.5 * (1 + x) / (1 - 7.56 * x / 0.25)))
    np.testing.assert_allclose(c[:, 1], hill, atol=1e-6)
    assert c[1, 1] < c[0, 1] == 1.0 and c[3, 1] == 0.0 and 1.0 < c[5, 1] < c[6, 1] < 1.52
    # the slope (the muscles' damping, made implicit in the step) against Hill's curve, float64
    with np.errstate(divide="ignore", invalid="ignore"):
        dx = 1e-6
        fd = lambda x: np.where(x >= 1, 0, np.where(x >= 0, (1 - x) / (1 + x / 0.25),  # noqa: E731
                                                    1.5 - 0.5 * (1 + x) / (1 - 7.56 * x / 0.25)))
        side = np.where(x >= 0, 1.0, -1.0)  # one-sided at the kink x = 0, from its own branch
        slope = (fd(x + side * dx) - fd(x)) / (side * dx) / vmax
    keep = x < 1
    np.testing.assert_allclose(c[keep, 4], slope[keep], rtol=1e-4, atol=1e-7)
    assert np.all(c[:, 4] <= 0) and c[3, 4] == 0.0 and c[0, 4] == pytest.approx(-5.0 / vmax)
    p = np.array([0.0, lo, hi, lo - 0.2, hi + 0.2, hi + 0.4])
    c = _curves(arm, p, np.zeros(len(p)), device)
    assert c[0, 0] == pytest.approx(1.0) and c[1, 0] == pytest.approx(0.5) and c[2, 0] == pytest.approx(0.5)
    assert c[0, 2] == 0 and c[0, 3] == 0  # no passive torque mid-range
    np.testing.assert_allclose(c[1, 2], t["relax_stiffness"][0, 0], rtol=1e-5)  # at the limit
    assert c[3, 2] > 10 * c[1, 2] and c[5, 3] < c[4, 3] < c[2, 3] < 0  # stiffening past the limits


LIGHT = """<mujoco><worldbody><body name="foot" pos="0 0 1"><joint name="ankle" axis="0 1 0" range="-150 150"/>
  <geom type="capsule" fromto="0 0 0 0.12 0 0" size="0.02" mass="0.3"/></body></worldbody>
  <actuator><motor joint="ankle" ctrlrange="-200 200"/></actuator></mujoco>"""


def test_loaded_light_link_follows_the_need_without_chatter(tmp_path, device):
    """A light link (a foot: 0.3 kg, 0.12 m, 200 N m muscles) keyed while a 1000 N push loads
    it by about 60 N m. With the force-velocity damping taken explicitly, the acceleration
    flipped sign at 18 % of the steps and the force missed the need by 32 % on average; taken
    implicitly (kernels/step.py, step 5) at 1 % and 2 %."""
    (tmp_path / "light.xml").write_text(LIGHT)
    sim = wa.Simulation(wa.load_character(tmp_path / "light.xml"), 1, dt=1e-3, device=device)
    sim.set_keys("ankle", [0.2, 0.4, 0.6], np.array([[0.8, -0.3, 0.5]]))
    sim.push("foot", np.array([0.0, 0.0, -1000.0]), 0.05, 0.6)
    qd, miss, need = [], [], []
    for _ in range(800):
        sim.step(1)
        qd.append(sim.qd[0, 0])
        miss.append(abs(sim.tau[0, 0] - sim.need[0, 0]))
        need.append(abs(sim.need[0, 0]))
    acc = np.diff(qd)
    assert np.mean(np.sign(acc[1:]) != np.sign(acc[:-1])) < 0.05
    assert np.mean(miss) < 0.05 * np.mean(need)


def test_force_velocity_lowers_torque_at_speed(arm, device):
    """A muscle asked for its maximum while the arm already moves fast gives less than at rest."""
    ch = arm.with_variants(strength_scale=[0.1])
    sim = wa.Simulation(ch, 2, dt=1e-3, device=device)
    sim.set_state(np.zeros((2, 1)), np.array([[0.0], [6.0]]))
    sim.set_keys("shoulder", [0.1], np.array([[3.0], [3.0]]))  # far and fast: the muscle saturates
    for _ in range(60):
        sim.step(1)
    assert sim.strain[:, 0, 0].min() == pytest.approx(1.0)
    tau = sim.tau[:, 0]
    assert tau[1] < 0.8 * tau[0]


def _key_errors(ch, preview, device):
    sim = wa.Simulation(ch, 1, dt=1e-3, device=device, preview=preview)
    sim.set_keys("shoulder", KEY_T, KEY_V[None])
    errs, done = [], 0
    for s in np.round(KEY_T * 1000).astype(int):
        sim.step(s - done)
        done = s
        errs.append(sim.q[0, 0] - KEY_V[len(errs)])
    sim.step(300)
    return np.abs(errs), abs(sim.q[0, 0] - KEY_V[-1])


def test_reinterpolation_with_unlimited_muscles_reproduces_the_keys(arm, device):
    """The re-fitted quintic lags the spline by an amount proportional to the preview H: within
    DESIGN.md's 0.001 rad at H = 40 ms, and converging as H shrinks; afterwards it holds."""
    ch = arm.with_variants(strength_scale=[1e4])  # 2e6 N m: effectively unlimited
    e40, hold = _key_errors(ch, 0.04, device)
    assert e40.max() < 1e-3 and hold < 1e-4
    e80, _ = _key_errors(ch, 0.08, device)
    e20, _ = _key_errors(ch, 0.02, device)
    assert e20.max() < e40.max() / 1.5 < e80.max() / 2.25


def test_clamped_spline_through_keys():
    t = np.array([[0.0, 0.3, 0.7, 1.2]])
    p = np.array([[0.1, 0.5, -0.2, 0.4]])
    coef = clamped_cubic(t, p, np.array([1.5]))
    for j, x in enumerate(t[0]):
        np.testing.assert_allclose(evaluate(coef, t, x)[0, 0], p[0, j], atol=1e-12)
    np.testing.assert_allclose(evaluate(coef, t, 0.0)[0, 1], 1.5)  # starts with the current velocity
    np.testing.assert_allclose(evaluate(coef, t, 1.2)[0, 1], 0.0, atol=1e-12)  # ends at rest
    for x in t[0, 1:-1]:  # C2 at interior knots
        lo, hi = evaluate(coef, t, x - 1e-9)[0], evaluate(coef, t, x + 1e-9)[0]
        np.testing.assert_allclose(lo[1:], hi[1:], atol=1e-5)
    # a batch: each row is its own spline, whatever the others are
    t2, p2, v2 = np.vstack([t, [0.0, 0.1, 0.5, 0.6]]), np.vstack([p, [0.0, -1.0, 2.0, 0.3]]), np.array([1.5, -0.7])
    both = clamped_cubic(t2, p2, v2)
    np.testing.assert_array_equal(both[:1], coef)
    np.testing.assert_array_equal(both[1:], clamped_cubic(t2[1:], p2[1:], v2[1:]))



def test_packed_keys_upload_as_the_same_keys_given_as_a_dict(humanoid, device, rng):
    """Keys handed over as PackedKeys (already on the device, as a feedback movement's kernel
    makes them) fit the same splines, to the last bit, as the same keys given as {dof: (times,
    values)}; as a mapping, PackedKeys reads back those keys."""
    n, W = 5, 4
    dofs = ("knee_flex_l", "hip_abd_r", "shoulder_flex_l")
    times = np.cumsum(rng.uniform(0.01, 0.2, (n, len(dofs), W)), 2)
    values = rng.uniform(-1.0, 1.0, (n, len(dofs), W))
    packed = wa.PackedKeys(dofs, wp.array(np.concatenate([times, values], 2).astype(np.float32), dtype=float,
                                          device=device))
    q = humanoid.rest_pose().repeat(n, 0)
    q[:, 7:] += rng.normal(0, 0.2, (n, humanoid.nq - 7))
    fitted = []
    for keys in (packed, {d: (times[:, c], values[:, c]) for c, d in enumerate(dofs)}):
        sim = wa.Simulation(humanoid, n, device=device)
        sim.set_state(q, np.zeros((n, humanoid.nv)))
        sim.step(3)
        sim.upload_keys(np.arange(n), keys)
        fitted.append([a.numpy() for a in (sim._st.seg_t, sim._st.seg_c, sim._st.seg_n, sim._st.hold, sim._st.end_t)])
    for a, b in zip(*fitted):
        np.testing.assert_array_equal(a, b)
    assert list(packed) == list(dofs) and "knee_flex_r" not in packed
    np.testing.assert_array_equal(packed["hip_abd_r"][1], values[:, 1].astype(np.float32))
    sim = wa.Simulation(humanoid, n, device=device)
    with pytest.raises(ValueError, match=r"packed keys must have shape \[4, 3, 2 W\]"):
        sim.upload_keys(np.arange(4), packed)
    with pytest.raises(ValueError, match="free root"):
        sim.upload_keys(np.arange(n), wa.PackedKeys(("root_x",) + dofs[1:], packed.keys))


def test_device_spline_fit_matches_the_float64_reference(humanoid, device, rng):
    """fit_keys_kernel (float32, on the device) against splines.from_state (float64, on the keys
    as uploaded): the same spline from each DOF's state through 1 ... max_keys keys. Evaluated
    across its span, p, p' and p'' are within 10 times what rounding the inputs to float32
    changes in the float64 spline (its conditioning at float32's precision)."""
    n, S = 6, 16
    sim = wa.Simulation(humanoid, n, device=device, max_keys=S)
    q, qd = humanoid.rest_pose().repeat(n, 0), np.zeros((n, humanoid.nv))
    q[:, 7:] += rng.normal(0, 0.2, (n, humanoid.nq - 7))
    qd[:, 6:] = rng.normal(0, 2.0, (n, humanoid.nv - 6))
    sim.set_state(q, qd)
    sim.step(25)  # moving, at a time other than 0
    q, qd, _, now = sim.rows_state(np.arange(n))
    dofs = humanoid.dof_names[6:6 + S]
    keys = {}
    for K, dof in enumerate(dofs, 1):  # K keys for the K-th DOF, spaced 0.01 to 0.3 s
        times = np.cumsum(rng.uniform(0.01, 0.3, (n, K)), 1)
        keys[dof] = (times, rng.uniform(-1.5, 1.5, (n, K)))
    sim.upload_keys(np.arange(n), keys)
    st = sim._st
    seg_t, seg_c, seg_n = st.seg_t.numpy().astype(float), st.seg_c.numpy().astype(float), st.seg_n.numpy()
    hold, end_t = st.hold.numpy(), st.end_t.numpy()
    ulp = lambda a: a * (1 + rng.choice([-1.0, 1.0], np.shape(a)) * 2.0**-24)  # noqa: E731 (one float32 rounding)
    for K, dof in enumerate(dofs, 1):
        k = humanoid.dof_index(dof)
        times, values = (a.astype(np.float32).astype(float) for a in keys[dof])  # as uploaded
        p0, v0 = q[:, humanoid.qpos_column(k)], qd[:, k]
        knots, coef = from_state(p0, v0, times, values)
        rounded = from_state(ulp(p0), ulp(v0), ulp(times), ulp(values))
        assert np.all(seg_n[:, k] == K)
        np.testing.assert_allclose(seg_t[:, k, :K] - now[:, None], knots[:, :-1], atol=1e-6)
        np.testing.assert_array_equal(hold[:, k], values[:, -1])
        np.testing.assert_allclose(end_t[:, k] - now, times[:, -1], atol=1e-6)
        err, spread = np.zeros(3), np.zeros(3)
        for x in np.linspace(0.0, times[:, -1].min(), 25):
            got = evaluate(seg_c[:, k, :K], np.concatenate([seg_t[:, k, :K], end_t[:, k, None]], 1) - now[:, None], x)
            ref = evaluate(coef, knots, x)
            err = np.maximum(err, np.abs(got - ref).max(0))
            spread = np.maximum(spread, np.abs(evaluate(rounded[1], rounded[0], x) - ref).max(0))
        assert np.all(err <= 10 * spread + 1e-9), (K, err, spread)

BOX = """<mujoco><worldbody><body name="box" pos="0 0 {z}"><freejoint/>
  <geom type="box" size="0.15 0.1 0.05" mass="10"/></body></worldbody></mujoco>"""


@pytest.mark.parametrize("implicit", [False, True])
def test_contact_forces_match_the_model_on_mujocos_kinematics(humanoid, device, implicit):
    """The accelerations the contact gives a humanoid pressed into the ground, tilted and moving
    (normal springs and dampers and the tangential dampers of a touchdown, on some corners of
    each foot), against the same model on MuJoCo's Jacobians (float64): each instance minus a
    twin 1 m up, which leaves the contact's share (muscles off, one short step of h), the
    contact's normal damping D = sum c J_z^T J_z made implicit where the scene asks for it:
    (M + h D)^-1 (f + J^T F) - M^-1 f (D = 0 where it does not)."""
    from warpanim.dynamics import set_down
    rng = np.random.default_rng(3)
    q = np.repeat(set_down(humanoid, humanoid.rest_pose(), 5e-4), 3, 0)
    q[:, 2] -= [0.002, 0.004, 0.003]
    q[:, 3:7] = [[1.0, 0.0, 0.0, 0.0], [0.9998, 0.02, 0.0, 0.0], [0.9999, 0.0, -0.015, 0.0]]
    qd = rng.normal(0.0, 0.3, (3, humanoid.nv))
    lifted = q.copy()
    lifted[:, 2] += 1.0
    dt = 1e-5
    sim = wa.Simulation(humanoid, 6, dt=dt, device=device, contact=wa.ContactParams(implicit_damping=implicit))
    sim.set_state(np.concatenate([q, lifted]), np.concatenate([qd, qd]))
    sim.relax([n for k, n in enumerate(humanoid.dof_names) if k >= 6])
    sim.step(1)
    acc = (sim.qd - np.concatenate([qd, qd])) / dt
    ours = acc[:3] - acc[3:]
    assert sim.support[:3].any(1).all() and not sim.support[3:].any()
    m = copy.deepcopy(humanoid.mj_model)  # PenaltyContact switches the feet's own contacts off
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    M = np.zeros((m.nv, m.nv))
    for i in range(3):
        contact = PenaltyContact(m, wa.simulation.ContactParams(), "foot_")
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = q[i], qd[i]
        mujoco.mj_forward(m, d)
        contact.apply(m, d)
        mujoco.mj_fullM(m, d, M)
        f = d.qfrc_passive - d.qfrc_bias
        ref = np.linalg.solve(M + implicit * dt * contact.damping, f + d.qfrc_applied) - np.linalg.solve(M, f)
        np.testing.assert_allclose(ours[i], ref, atol=1e-3 * np.abs(ref).max())


def test_inverse_dynamics_leaves_out_the_contact_a_movement_lifts(humanoid, device):
    """While a movement lifts a support group (its swing), the needed forces are the hybrid
    inverse dynamics against the contact on the other support points only; once its final
    condition holds, against all of it. The humanoid stands pressed into the ground, so that the
    left foot carries about half its weight."""
    from warpanim.conditions import Elapsed
    from warpanim.dynamics import hybrid_dynamics, set_down
    legs = [n for n in humanoid.dof_names if n.endswith("_l") and n.split("_")[0] in ("hip", "knee", "ankle")]

    class Lift(wa.ElementaryMovement):
        name, dofs, swing = "lift", tuple(legs), ("left_foot",)
        final = Elapsed(at_least=0.003)

        def keys(self, t, state, params):
            return {d: (np.array([0.2]), state.p(d)[:, None]) for d in legs}

    q = set_down(humanoid, humanoid.rest_pose(), 2e-3)
    sim = wa.Simulation(humanoid, 1, dt=1e-3, device=device)
    sim.set_state(q, np.zeros((1, humanoid.nv)))
    sched = wa.Scheduler(sim, Lift(), tick=1e-3)
    body = np.asarray(humanoid.support_body) - 1  # world excluded, as in xfrc
    left = body == humanoid.body_names.index("foot_l")
    lifted = []
    for _ in range(6):
        q0, qd0, cmd, contact = sim.q, sim.qd, sim._st.qdd_cmd.numpy().copy(), sim.contact
        sched.run(duration=1e-3)
        need = {}
        for name, leave_out in (("lifted", left), ("all", np.zeros_like(left))):
            xfrc = np.zeros((1, humanoid.nbody, 6))
            np.add.at(xfrc[0], body[~leave_out], contact[0, ~leave_out])
            need[name] = hybrid_dynamics(humanoid, q0, qd0, cmd, xfrc, device=device)[1]
        assert np.abs(need["lifted"] - need["all"]).max() > 10.0  # the left foot's contact matters
        match = [np.abs(sim.need - v).max() < 1e-3 * np.abs(v).max() for v in need.values()]
        assert sum(match) == 1
        lifted.append(match[0])
    assert lifted == [True] * 3 + [False] * 3


def test_a_movement_whose_swing_alternates_says_what_it_lifts(humanoid, device):
    """A feedback movement that swings its two feet in turn (``lifted``) lifts, at each tick, the
    support points of the group it names then; it keeps a per-instance tick count between ticks
    (MovementState.keep / kept). A mask of the wrong shape is a clear error."""
    from warpanim.conditions import Elapsed

    class Alternate(wa.ElementaryMovement):
        name, dofs, swing, feedback = "alternate", ("hip_flex_l",), ("left_foot", "right_foot"), True
        final = Elapsed(at_least=0.05)
        shape, ticks = None, 0

        def keys(self, t, state, params):
            self.ticks += int(t[0] > 0)
            state.keep("ticks", state.kept("ticks") + 1 if t[0] > 0 else np.zeros(len(t), int))
            return {"hip_flex_l": (np.array([0.1]), state.p("hip_flex_l")[:, None])}

        def lifted(self, t, state, params):
            mask = np.stack([t < 0.01, t >= 0.01], 1)
            return mask if self.shape is None else mask[:, :self.shape]

    left, right = humanoid.support_group("left_foot"), humanoid.support_group("right_foot")
    sim = wa.Simulation(humanoid, 2, device=device)
    move = Alternate()
    sched = wa.Scheduler(sim, move, tick=0.005)
    seen = []
    for _ in range(4):
        sched.run(duration=0.005)
        lift = sched._sl.lift.numpy()[:, 0]
        seen.append((bool(lift[:, left].all()), bool(lift[:, right].all()), int(lift.sum())))
    assert seen == [(True, False, 2 * len(left)), (False, True, 2 * len(right)), (False, True, 2 * len(right)),
                    (False, True, 2 * len(right))]
    assert move.ticks > 2 and list(sched._memo[0]["ticks"]) == [move.ticks] * 2
    move.shape = 1
    with pytest.raises(wa.MovementError, match=r"lifted\(\) must return \[2, 2\] \(instances, swing groups"):
        wa.Scheduler(wa.Simulation(humanoid, 2, device=device), move).run(duration=0.01)


def test_read_outs_are_copies(humanoid, device):
    """A state read before a step keeps its values (on the CPU, warp's numpy() is a view)."""
    sim = wa.Simulation(humanoid, 1, device=device)
    before = [sim.q, sim.qd, sim.tau, sim.contact]
    sim.step(5)
    assert all(np.abs(b - a).max() > 0 for b, a in zip(before, [sim.q, sim.qd, sim.tau, sim.contact]))


def test_free_fall_matches_half_g_t_squared(write_mjcf, device):
    ch = wa.load_character(write_mjcf(BOX.format(z=10.0)))
    sim = wa.Simulation(ch, 1, dt=1e-3, device=device)
    sim.step(500)
    t = 0.5
    # semi-implicit Euler: z = z0 - g dt^2 n (n + 1) / 2 exactly; within dt of 1/2 g t^2
    n = 500
    np.testing.assert_allclose(sim.q[0, 2], 10.0 - 9.81 * 1e-6 * n * (n + 1) / 2, atol=1e-4)
    assert abs(sim.q[0, 2] - (10.0 - 0.5 * 9.81 * t * t)) < 9.81 * t * 1e-3
    assert not sim.support.any()


def test_box_dropped_comes_to_rest_without_drift(write_mjcf, device):
    ch = wa.load_character(write_mjcf(BOX.format(z=0.3)))
    sim = wa.Simulation(ch, 1, dt=1e-3, device=device)
    sim.set_state(np.array([[0, 0, 0.3, np.cos(0.1), np.sin(0.1), 0, 0]]), np.array([[0.5, 0, 0, 0, 1, 0]]))
    sim.step(2000)
    q1 = sim.q.copy()
    sim.step(1000)
    assert np.abs(sim.q - q1).max() < 1e-5  # no drift, no jitter in the last second
    assert np.abs(sim.qd).max() < 1e-3
    # resting flat on its face: penetration m g / (4 k)
    np.testing.assert_allclose(sim.q[0, 2], 0.05 - 10 * 9.81 / (4 * wa.ContactParams().stiffness), atol=2e-4)
    assert sim.support.sum() == 4


def test_contact_damping_is_implicit_on_a_light_body(write_mjcf, device):
    """A 1 kg box dropped onto the ground with 2000 N s/m of normal damping per corner: 4 c dt / m = 8
    per step, four times what an explicit damper takes (c dt / m < 2; the springs, 4 k dt^2 / m
    = 0.4, are well within theirs). The contact's damping is made implicit in the step
    (kernels/dynamics.py, contact_damping, ContactParams.implicit_damping): the box comes to rest
    on its face, without jitter, sunk by m g / (4 k); with the damping explicit, it blows up."""
    ch = wa.load_character(write_mjcf(BOX.format(z=0.08).replace('mass="10"', 'mass="1"')))
    contact = wa.ContactParams(damping=2000.0, implicit_damping=True)
    sim = wa.Simulation(ch, 1, dt=1e-3, device=device, contact=contact)
    sim.set_state(np.array([[0, 0, 0.08, np.cos(0.05), np.sin(0.05), 0, 0]]), np.array([[0, 0, -0.5, 0, 0, 0]]))
    sim.step(1000)
    assert sim.status[0] == 0
    q1 = sim.q.copy()
    sim.step(500)
    assert np.abs(sim.q - q1).max() < 1e-6 and np.abs(sim.qd).max() < 1e-4
    np.testing.assert_allclose(sim.q[0, 2], 0.05 - 9.81 / (4 * contact.stiffness), atol=1e-6)
    assert sim.support.sum() == 4
    explicit = wa.Simulation(ch, 1, dt=1e-3, device=device, contact=wa.ContactParams(damping=2000.0, implicit_damping=False))
    explicit.set_state(np.array([[0, 0, 0.08, np.cos(0.05), np.sin(0.05), 0, 0]]), np.array([[0, 0, -0.5, 0, 0, 0]]))
    explicit.step(1000)
    assert explicit.status[0] == 1  # failed: a runaway state


def test_box_on_static_box(write_mjcf, device):
    ch = wa.load_character(write_mjcf(BOX.format(z=0.6)))
    table = wa.ContactParams(boxes=[((0, 0, 0.2), (0.5, 0.5, 0.2))])
    sim = wa.Simulation(ch, 1, dt=1e-3, device=device, contact=table)
    sim.step(2000)
    assert sim.q[0, 2] == pytest.approx(0.4 + 0.05, abs=1e-3)  # on the table top, not the floor
    assert np.abs(sim.qd).max() < 1e-3


def test_humanoid_stands_holding_its_pose(humanoid, device):
    sim = wa.Simulation(humanoid, 2, dt=1e-3, device=device)
    q0 = sim.q.copy()
    sim.step(3000)
    assert np.all(sim.status == 0)
    assert np.abs(sim.q[:, 7:] - q0[:, 7:]).max() < 0.02  # joints hold
    assert np.abs(sim.q[:, 2] - q0[:, 2]).max() < 0.01  # the pelvis stays up
    feet = [k for k, n in enumerate(humanoid.support_point_names) if n.startswith("foot_")]
    others = np.setdiff1d(np.arange(len(humanoid.support_point_names)), feet)
    left = [k for k in feet if humanoid.support_point_names[k].startswith("foot_l")]
    right = np.setdiff1d(feet, left)
    assert sim.support[:, left].any(1).all() and sim.support[:, right].any(1).all()
    assert not sim.support[:, others].any()  # only the feet touch
    # muscles carry the weight within their strength
    assert np.all(np.abs(sim.tau[:, 6:]) <= np.maximum(humanoid.strength_pos, humanoid.strength_neg)[0, 6:] * 1.5)


def test_passive_humanoid_collapses_like_a_ragdoll(humanoid, device):
    ch = humanoid.with_variants(strength_scale=[1e-9])
    sim = wa.Simulation(ch, 1, dt=1e-3, device=device)
    sim.step(3000)
    assert sim.status[0] == 0 and np.all(np.isfinite(sim.q))
    assert sim.q[0, 2] < 0.4  # down on the ground
    assert np.abs(sim.qd).max() < 5.0  # settled, not exploding
    assert sim.support.sum() > 4


def test_landing_from_a_drop_stays_stable(humanoid, device):
    """Dropped from 30 cm in a rigid keyframed pose: no blow-up and bounded penetration for 3 s.
    (Absorbing the landing and keeping balance is the work of movements, not of the step.)"""
    sim = wa.Simulation(humanoid, 1, dt=1e-3, device=device)
    q = sim.q.copy()
    q[0, 2] += 0.3
    sim.set_state(q, np.zeros((1, humanoid.nv)))
    lowest = np.inf
    for _ in range(60):
        sim.step(50)
        x = wa.dynamics.forward_kinematics(humanoid, sim.q, device=device)[0]
        foot = humanoid.body_names.index("foot_l")
        lowest = min(lowest, x[foot, 2] - 0.068)  # the sole is 68 mm below the ankle
        assert sim.status[0] == 0 and np.abs(sim.qd).max() < 30.0
    assert lowest > -0.02


def test_humanoid_dropped_comes_to_rest(humanoid, device, rng):
    """Dropped upright, on its back, on its front and in random orientations, holding its
    standing pose: it lands, falls over where it must and lies still, with no drift or jitter."""
    def quat(axis, angle):
        return np.r_[np.cos(angle / 2), np.sin(angle / 2) * np.asarray(axis) / np.linalg.norm(axis)]
    orients = [quat([0, 0, 1], 0), quat([0, 1, 0], -np.pi / 2), quat([0, 1, 0], np.pi / 2), quat([1, 0, 0], np.pi / 2)]
    orients += [quat(rng.normal(size=3), rng.uniform(0, np.pi)) for _ in range(4)]
    sim = wa.Simulation(humanoid, len(orients), dt=1e-3, device=device)
    q = sim.q.copy()
    q[:, 3:7] = orients
    q[1:, 2] = 1.0
    q[0, 2] += 0.3
    sim.set_state(q, np.zeros((len(orients), humanoid.nv)))
    sim.step(6000)
    before = sim.q.copy()
    sim.step(2000)
    assert np.all(sim.status == 0)
    assert np.abs(sim.qd).max() < 0.01  # at rest: m/s, rad/s
    assert np.abs(sim.q - before).max() < 1e-3  # no drift over the last 2 s: m, rad
    assert np.all(sim.support.sum(1) >= 3)


def test_push_moves_the_pushed_instance_only(humanoid, device):
    sim = wa.Simulation(humanoid, 2, dt=1e-3, device=device)
    sim.push("torso", np.array([[0, 0, 0], [150.0, 0, 0]]), start=0.1, duration=0.2)
    sim.step(400)
    assert sim.qd[1, 0] > 0.05 + abs(sim.qd[0, 0])


def test_pushes_add_up_to_the_impulse(write_mjcf, device):
    """A free 3 kg box without gravity or ground: each push adds F d / m to its velocity."""
    box = wa.load_character(write_mjcf('<mujoco><option gravity="0 0 0"/><worldbody><body name="b" pos="0 0 1">'
                                       '<freejoint/><geom type="box" size="0.1 0.1 0.1" mass="3"/></body>'
                                       '</worldbody></mujoco>'))
    sim = wa.Simulation(box, 2, dt=1e-3, device=device, contact=wa.ContactParams(ground=False), max_pushes=2)
    sim.push("b", [6.0, 0, 0], start=0.1, duration=0.2)
    sim.push("b", [0, -3.0, 0], start=0.25, duration=0.1, instances=[1])
    sim.step(500)
    np.testing.assert_allclose(sim.qd[:, :3], [[0.4, 0, 0], [0.4, -0.1, 0]], atol=1e-4)
    sim.push("b", [1.0, 0, 0], start=1.0, duration=0.1, instances=[0])
    with pytest.raises(ValueError, match="at most max_pushes=2"):
        sim.push("b", [1.0, 0, 0], start=1.0, duration=0.1)


def test_nan_instance_is_frozen_and_others_are_untouched(humanoid, device):
    def run(poison):
        sim = wa.Simulation(humanoid, 3, dt=1e-3, device=device, fps=50)
        q = sim.q.copy()
        q[:, 7:] += np.array([0.02, -0.03, 0.01])[:, None]
        if poison:
            q[1, 9] = np.nan
        sim.set_state(q, np.zeros((3, humanoid.nv)))
        sim.set_keys("knee_flex_l", [0.2, 0.4], np.tile([0.5, 0.2], (3, 1)))
        sim.step(150)
        sim.step(150)
        return sim
    a, b = run(False), run(True)
    assert list(b.status) == [0, 1, 0]
    np.testing.assert_array_equal(a.q[[0, 2]], b.q[[0, 2]])  # bit for bit
    np.testing.assert_array_equal(a.frames()[1][:, [0, 2]], b.frames()[1][:, [0, 2]])


def test_same_inputs_give_bitwise_identical_results(humanoid, device):
    def run():
        sim = wa.Simulation(humanoid, 4, dt=1e-3, device=device, fps=30)
        sim.set_keys("hip_flex_r", [0.3, 0.6], np.tile([0.6, 0.0], (4, 1)))
        sim.step(200)
        sim.step(100)
        return sim.q, sim.frames()[1]
    (q1, f1), (q2, f2) = run(), run()
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(f1, f2)


def test_cpu_threads_step_their_shares_bit_for_bit(humanoid, rng):
    """On the CPU the step runs in threads, each over a share of the instances (three shares of
    16 here, with frames, keys, a push and contacts): every instance's motion and frames are
    those of one thread, to the last bit."""
    q0 = np.tile(humanoid.rest_pose()[:1], (48, 1))
    q0[:, 7:] += rng.normal(0.0, 0.05, (48, humanoid.nq - 7))

    def run(threads):
        sim = wa.Simulation(humanoid, 48, dt=1e-3, device="cpu", fps=30, threads=threads)
        assert sim.threads == threads
        sim.set_state(wa.dynamics.set_down(humanoid, q0, 5e-4), np.zeros((48, humanoid.nv)))
        sim.set_keys("hip_flex_r", [0.1, 0.3], np.tile([0.4, 0.0], (48, 1)))
        sim.push("torso", [80.0, 0.0, 0.0], 0.05, 0.1, instances=np.arange(0, 48, 5))
        sim.step(150)
        sim.step(100)
        return sim.q, sim.qd, sim.frames()[1]
    for a, b in zip(run(1), run(3)):
        np.testing.assert_array_equal(a, b)
    assert wa.Simulation(humanoid, 20, device="cpu", threads=4).threads == 1  # at least 16 instances a thread
    with pytest.raises(ValueError, match="threads must be >= 1"):
        wa.Simulation(humanoid, 20, device="cpu", threads=0)


def test_frames_are_recorded_at_fps(arm, device):
    sim = wa.Simulation(arm, 2, dt=1e-3, device=device, fps=100)
    sim.set_keys("shoulder", [0.2], np.array([[1.0], [0.5]]))
    at_0 = sim.q.copy()
    sim.step(25)
    sim.step(25)
    at_50 = sim.q.copy()
    sim.step(5)
    times, q = sim.frames()
    np.testing.assert_allclose(times, np.arange(0, 6) * 0.01)
    assert q.shape == (6, 2, 1)
    np.testing.assert_array_equal(q[0], at_0)  # frame 0: before the first step
    np.testing.assert_array_equal(q[-1], at_50)  # step 50 is a frame; the last 5 steps are not
    assert sim.time == pytest.approx(0.055)


def test_frames_at_an_fps_that_does_not_divide_the_step(arm, device):
    sim = wa.Simulation(arm, 1, dt=1e-3, device=device, fps=30)
    sim.set_keys("shoulder", [0.5], np.array([[1.0]]))
    log = {}
    for s in range(1, 301):
        sim.step(1)
        log[s] = sim.q.copy()
    times, q = sim.frames()
    np.testing.assert_allclose(times, np.arange(10) / 30)  # exact frame times, 30 fps
    for k in range(1, 10):  # each frame is the state at the step nearest k / 30 s
        np.testing.assert_array_equal(q[k], log[int(round(k / 30 / 1e-3))])


def test_simulation_errors(humanoid, arm, device):
    with pytest.raises(ValueError, match="num_instances"):
        wa.Simulation(humanoid, 0, device=device)
    sim = wa.Simulation(arm, 2, device=device)
    with pytest.raises(KeyError, match="no DOF 'elbow'"):
        sim.set_keys("elbow", [0.1], np.zeros((2, 1)))
    with pytest.raises(ValueError, match="strictly increasing"):
        sim.set_keys("shoulder", [0.2, 0.1], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="'shoulder': key times must be > 0"):
        sim.set_keys("shoulder", [0.0, 0.1], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="strictly increasing"):  # equal where the fit reads them (float32)
        sim.set_keys("shoulder", [0.1, 0.1 + 1e-12], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="'shoulder': key times and values must be finite"):
        sim.set_keys("shoulder", [0.1, 0.2], np.array([[0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match=r"values must have shape \[2, K\]"):
        sim.set_keys("shoulder", [0.2], np.zeros((3, 1)))
    with pytest.raises(ValueError, match="free root"):
        wa.Simulation(humanoid, 1, device=device).set_keys("root_x", [0.1], np.zeros((1, 1)))
    with pytest.raises(ValueError, match="contact friction"):
        wa.Simulation(arm, 1, device=device, contact=wa.ContactParams(friction=-1))


def test_humanoid_muscle_table_is_applied(humanoid):
    t = muscle_table(humanoid)
    assert t["vmax"][humanoid.dof_index("knee_flex_l")] == 35.0
    assert t["vmax"][humanoid.dof_index("spine_rot")] == 15.0
    assert t["vmax"][humanoid.dof_index("knee_rot_l")] == 30.0  # the default section
    np.testing.assert_array_equal(t["peak_neg"], humanoid.strength_neg)


@pytest.mark.parametrize("text, match", [
    ('[default]\nvmx = 3.0\n', r"arm.muscles.toml: \[default\] unknown key 'vmx'; did you mean 'vmax'\?"),
    ('[dof."elbow*"]\nvmax = 3.0\n', r'\[dof."elbow\*"\] matches no DOF'),
    ('[default]\nrise = "fast"\n', "rise must be a number"),
    ('[default]\nvmax = -1.0\n', "vmax must be > 0"),
    ('[muscles]\n', r"unknown table \[muscles\]"),
    ('[default\n', "arm.muscles.toml"),
])
def test_muscle_table_errors(tmp_path, text, match):
    (tmp_path / "arm.xml").write_text(ARM)
    (tmp_path / "arm.muscles.toml").write_text(text)
    from warpanim.muscles import MuscleTableError
    with pytest.raises(MuscleTableError, match=match):
        muscle_table(wa.load_character(tmp_path / "arm.xml"))


def test_muscle_table_overrides(tmp_path):
    (tmp_path / "arm.xml").write_text(ARM)
    (tmp_path / "arm.muscles.toml").write_text('[dof."shoulder"]\nvmax = 3.0\noptimum = 0.5\nrelax_stiffness = 7\n')
    t = muscle_table(wa.load_character(tmp_path / "arm.xml"))
    assert (t["vmax"][0], t["optimum"][0], t["relax_stiffness"][0, 0]) == (3.0, 0.5, 7.0)


def test_scaled_variants_stand_on_the_ground(humanoid, device):
    ch = humanoid.with_variants(body_scale=[0.85, 1.15])
    sim = wa.Simulation(ch, 2, dt=1e-3, device=device)
    np.testing.assert_allclose(sim.q[:, 2], humanoid.rest_pose()[0, 2] * np.array([0.85, 1.15]), rtol=1e-6)
    sim.step(1000)
    assert np.all(sim.status == 0)
    np.testing.assert_allclose(sim.q[:, 2], humanoid.rest_pose()[0, 2] * np.array([0.85, 1.15]), atol=5e-3)


def test_a_scaled_variants_contact_is_the_unscaled_ones_on_its_own_scales(humanoid, device):
    """Contact stiffness x s^2 and damping x s^2.5 for body scale s (ContactParams): a variant
    pressed into the ground, tilted and moving as the unscaled one does on its own length (s) and
    time (sqrt(s)) scales gets the unscaled one's contact forces times s^3 (as its weight) and
    torques times s^4, normal and tangential, on every support point."""
    from warpanim.dynamics import set_down
    s = 0.8
    ch = humanoid.with_variants(body_scale=[1.0, s])
    q = np.repeat(set_down(humanoid, humanoid.rest_pose(), 5e-4), 2, 0)
    q[:, 2] -= 0.003
    q[:, 3:7] = [0.9998, 0.015, -0.01, 0.0]
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    qd = np.repeat(np.random.default_rng(4).normal(0.0, 0.3, (1, humanoid.nv)), 2, 0)
    q[1, :3] *= s  # lengths x s, linear velocities x sqrt(s), angular ones / sqrt(s)
    qd[1, :3] *= np.sqrt(s)
    qd[1, 3:] /= np.sqrt(s)
    sim = wa.Simulation(ch, 2, device=device)
    sim.set_state(q, qd)
    f = sim.contact  # [2, nsp, 6], of the state set
    assert (np.abs(f[0, :, 2]) > 1.0).sum() >= 4 and np.abs(f[0, :, :2]).max() > 1.0
    np.testing.assert_allclose(f[1, :, :3], s ** 3 * f[0, :, :3], rtol=1e-3, atol=1e-3 * np.abs(f[0, :, :3]).max())
    np.testing.assert_allclose(f[1, :, 3:], s ** 4 * f[0, :, 3:], rtol=1e-3, atol=1e-3 * np.abs(f[0, :, 3:]).max())


@pytest.mark.parametrize("n, sms, block", [(8192, 132, 32), (16896, 132, 128), (65536, 132, 256),
                                           (100, 132, 32), (8192, 16, 256)])
def test_default_block_dim_gives_every_sm_a_block(monkeypatch, n, sms, block):
    import types

    from warpanim import simulation
    monkeypatch.setattr(simulation.wp, "get_device", lambda d=None: types.SimpleNamespace(sm_count=sms))
    assert simulation.default_block_dim(n, "cuda:0") == block
    assert simulation.default_block_dim(n, "cuda:0") * sms <= max(n, 32 * sms)


def test_outcomes_against_per_step_reference(humanoid, device):
    """Outcomes accumulated on the device against the same quantities read back every step
    (muscle use and work) and against MuJoCo's centre of mass (mj_kinematics / mj_comPos)."""
    import mujoco
    n = 3
    with pytest.raises(ValueError, match="outcomes=True"):
        wa.Simulation(humanoid, n, device=device).outcomes()
    sim = wa.Simulation(humanoid, n, dt=1e-3, device=device, outcomes=True)
    sim.set_keys("knee_flex_l", [0.15, 0.3], np.tile([0.6, 0.1], (n, 1)))
    sim.push("torso", np.array([[0, 0, 0], [120.0, 0, 0], [0, -80.0, 0]]), start=0.05, duration=[0.1, 0.1, 0.2])
    mjm = humanoid.mj_model
    mjd = mujoco.MjData(mjm)

    def com(qs):
        out = []
        for q in qs.astype(float):
            mjd.qpos[:] = q
            mujoco.mj_kinematics(mjm, mjd)
            mujoco.mj_comPos(mjm, mjd)
            out.append(mjd.subtree_com[0].copy())
        return out
    mt = muscle_table(humanoid)
    work, peak, use, comz, rate = np.zeros(n), np.zeros(n), np.zeros(n), [com(sim.q)], np.zeros(n)
    for _ in range(300):
        qd0, s0 = sim.qd.astype(float), sim.strain[:, 6:].astype(float)
        sim.step(1)
        work += np.abs(sim.tau.astype(float) * qd0).sum(1) * 1e-3
        s = sim.strain.max(2)[:, 6:]  # the actuated DOFs (after the free root's 6)
        peak, use = np.maximum(peak, s.max(1)), use + s.mean(1)
        change = sim.strain[:, 6:].astype(float) - s0  # [n, nv - 6, 2]
        limit = np.where(change > 0, mt["rise"][6:, None], mt["fall"][6:, None]) * 1e-3
        rate = np.maximum(rate, (np.abs(change) / limit).max((1, 2)))
        comz.append(com(sim.q))
    comz = np.array(comz)  # [1 + steps, n, 3]
    o = sim.outcomes()
    np.testing.assert_allclose(o["work"], work, rtol=1e-4)
    np.testing.assert_allclose(o["muscle_peak"], peak, rtol=1e-6)
    np.testing.assert_allclose(o["strain_rate_peak"], rate, rtol=1e-3)
    assert np.all(rate > 0.5) and np.all(o["strain_rate_peak"] <= 1 + 1e-4)  # the keyed knee rose at its limit
    np.testing.assert_allclose(o["muscle_mean"], use / 300, rtol=1e-4)
    np.testing.assert_allclose(o["com_height_final"], comz[-1, :, 2], atol=2e-5)
    np.testing.assert_allclose(o["com_height_min"], comz[:, :, 2].min(0), atol=2e-5)
    np.testing.assert_allclose(o["com_height_max"], comz[:, :, 2].max(0), atol=2e-5)
    np.testing.assert_allclose(o["com_height_mean"], comz[1:, :, 2].mean(0), atol=2e-5)
    path = np.hypot(*np.diff(comz[:, :, :2], axis=0).transpose(2, 0, 1)).sum(0)
    np.testing.assert_allclose(o["path_length"], path, rtol=1e-3, atol=2e-5)
    assert o["distance"][1] > 0.01 and o["distance"][2] > 0.01  # pushed ones moved
    assert np.all(o["distance"] <= o["path_length"] + 1e-5)
    assert np.all(o["muscle_peak"] > 0) and np.all(o["work"] > 0)


def test_an_instance_does_not_depend_on_the_other_variants(humanoid, device):
    """Variant k's muscles, passive ones included, are its own: the same variant alone or
    beside others gives the same motion, bit for bit."""
    def run(strength, scale):
        ch = humanoid.with_variants(strength_scale=strength, body_scale=scale)
        sim = wa.Simulation(ch, len(strength), dt=1e-3, device=device)
        sim.set_keys("knee_flex_l", [0.2, 0.4], np.tile([1.2, 0.2], (len(strength), 1)))
        sim.set_keys("hip_flex_r", [0.3], np.tile([-0.6], (len(strength), 1)))  # toward its limit
        sim.step(300)
        return sim.q, muscle_table(ch)["relax_stiffness"]
    both, k2 = run([0.5, 2.0], [1.1, 0.9])
    alone, k1 = run([2.0], [0.9])
    np.testing.assert_array_equal(both[1], alone[0])
    np.testing.assert_array_equal(k2[1], k1[0])
    assert np.all(k2[1] >= k2[0]) and np.any(k2[1] > k2[0])


def test_one_instance_recording_a_frame_per_step(humanoid, device):
    """N = 1 with chunks of one step that each end on a frame (a scheduler ticking every step):
    the frame buffer must hold nq values, not the placeholder's one."""
    sim = wa.Simulation(humanoid, 1, dt=1e-3, device=device, fps=100)
    for _ in range(30):
        sim.step(1)
    t, q = sim.frames()
    assert q.shape == (4, 1, humanoid.nq)
    np.testing.assert_array_equal(q[-1], sim.q)
