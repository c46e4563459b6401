"""wa.dynamics against MuJoCo (float64) on the humanoid, hand-written models and random trees.

Tolerances (norm-wise relative, per instance): tau, M and the CoM's velocity 1e-4, qdd 2e-3, body positions 1e-5 m.
"""

import mujoco
import numpy as np
import pytest

import warpanim as wa
from mjref import mj_eval, random_states, random_tree_mjcf, reference_model, rel_err

N = 16

# Hand-written models: a double pendulum on slides, a fixed-base arm with a ball shoulder,
# a free body with armature and damping on the root, two free bodies (a forest).
HANDWRITTEN = {
    "slider_pendulum": """
<mujoco><option gravity="0 0 -9.81"/><worldbody>
  <body name="cart" pos="0 0 1"><joint name="x" type="slide" axis="1 0 0" damping="0.3" armature="0.1"/>
    <joint name="y" type="slide" axis="0 1 0" stiffness="5" springref="0.2"/>
    <geom type="box" size=".2 .1 .05" mass="3"/>
    <body name="link1" pos="0 0 -.05"><joint name="h1" axis="0 1 0" damping=".05" ref="0.3"/>
      <geom type="capsule" fromto="0 0 0 0 0 -.5" size=".03" mass="1"/>
      <body name="link2" pos="0 0 -.5" euler="0 0 30"><joint name="h2" axis="1 1 0" stiffness="3" springref="-0.4"/>
        <geom type="capsule" fromto="0 0 0 .3 0 -.3" size=".03" mass="0.7"/></body></body></body>
</worldbody></mujoco>""",
    "ball_arm": """
<mujoco><worldbody>
  <body name="upper" pos="0 0 1.5"><joint name="shoulder" type="ball" range="0 90" damping="0.4" armature="0.02"/>
    <geom type="capsule" fromto="0 0 0 0 0 -.3" size=".04" mass="2"/>
    <body name="lower" pos="0 0 -.3"><joint name="elbow" axis="0 1 0" range="0 150"/>
      <geom type="capsule" fromto="0 0 0 .25 0 0" size=".03" mass="1.2"/></body></body>
</worldbody></mujoco>""",
    "two_free_bodies": """
<mujoco><worldbody>
  <body name="a" pos="0 0 1"><joint name="a_root" type="free" armature="0.05" damping="0.2"/>
    <geom type="box" size=".1 .2 .3" mass="2"/>
    <body name="a_tail" pos=".1 0 -.3"><joint name="tail" axis="0 0 1"/><geom type="sphere" size=".05" pos=".1 0 0" mass=".3"/></body></body>
  <body name="b" pos="1 0 1"><freejoint name="b_root"/><geom type="ellipsoid" size=".1 .15 .2" mass="1.5"/></body>
</worldbody></mujoco>""",
}

TREES = [dict(seed=s, nbody=n, free_root=f, two_trees=t)
         for s, n, f, t in [(1, 8, True, True), (2, 12, True, False), (3, 6, False, False), (4, 10, False, True)]]


def _load(name, write_mjcf):
    if name == "humanoid":
        return wa.load_character("humanoid")
    if name in HANDWRITTEN:
        return wa.load_character(write_mjcf(HANDWRITTEN[name], f"{name}.xml"))
    t = TREES[int(name[4:])]
    text = random_tree_mjcf(np.random.default_rng(t["seed"]), t["nbody"], t["free_root"], t["two_trees"])
    return wa.load_character(write_mjcf(text, f"{name}.xml"))


MODELS = ["humanoid", *HANDWRITTEN, *(f"tree{i}" for i in range(len(TREES)))]


@pytest.fixture(params=MODELS)
def model(request, write_mjcf):
    return _load(request.param, write_mjcf)


def test_inverse_dynamics_matches_mj_inverse(model, rng, device):
    q, qd, qdd = random_states(model, N, rng)
    tau = wa.dynamics.inverse_dynamics(model, q, qd, qdd, device=device)
    ref = mj_eval(reference_model(model), q, qd, qdd)["qfrc_inverse"]
    assert rel_err(tau, ref).max() < 1e-4


def test_mass_matrix_matches_mj_fullM(model, rng, device):
    q, _, _ = random_states(model, N, rng)
    M = wa.dynamics.mass_matrix(model, q, device=device)
    ref = mj_eval(reference_model(model), q)["M"]
    assert rel_err(M, ref).max() < 1e-4
    np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
    assert np.linalg.eigvalsh(M.astype(np.float64)).min() > 0


def test_forward_dynamics_matches_mj_forward(model, rng, device):
    q, qd, _ = random_states(model, N, rng)
    tau = rng.normal(scale=3.0, size=(N, model.nv))
    qdd = wa.dynamics.forward_dynamics(model, q, qd, tau, device=device)
    ref = mj_eval(reference_model(model), q, qd, tau=tau)["qacc"]
    assert rel_err(qdd, ref).max() < 2e-3


def test_forward_kinematics_matches_mj_kinematics(model, rng, device):
    q, _, _ = random_states(model, N, rng)
    x = wa.dynamics.forward_kinematics(model, q, device=device)
    ref = mj_eval(reference_model(model), q)
    assert x.shape == (N, model.nbody, 7)
    np.testing.assert_allclose(x[..., :3], ref["xpos"], atol=1e-5)
    # quaternions: the same rotation (q and -q are equal rotations)
    assert np.abs(np.abs(np.sum(x[..., 3:] * ref["xquat"], axis=-1)) - 1).max() < 1e-5


def test_centre_of_mass_matches_mujoco_subtree_com(model, rng, device):
    q, _, _ = random_states(model, N, rng)
    c = wa.dynamics.centre_of_mass(model, q, device=device)
    assert c.shape == (N, 3)
    np.testing.assert_allclose(c, mj_eval(reference_model(model), q)["com"], atol=1e-5)


def test_centre_of_mass_velocity_matches_mujoco_subtree_linvel(model, rng, device):
    q, qd, _ = random_states(model, N, rng)
    v = wa.dynamics.centre_of_mass_velocity(model, q, qd, device=device)
    assert v.shape == (N, 3)
    assert rel_err(v, mj_eval(reference_model(model), q, qd)["com_vel"]).max() < 1e-4


def test_body_motion_matches_mujoco_in_one_launch(model, rng, device):
    """body_motion: the bodies' poses, the centre of mass and its velocity at once, each as
    MuJoCo has it (and as the three functions that compute them apart)."""
    q, qd, _ = random_states(model, N, rng)
    x, c, v = wa.dynamics.body_motion(model, q, qd, device=device)
    ref = mj_eval(reference_model(model), q, qd)
    assert x.shape == (N, model.nbody, 7) and c.shape == v.shape == (N, 3)
    np.testing.assert_allclose(x[..., :3], ref["xpos"], atol=1e-5)
    assert np.abs(np.abs(np.sum(x[..., 3:] * ref["xquat"], axis=-1)) - 1).max() < 1e-5
    np.testing.assert_allclose(c, ref["com"], atol=1e-5)
    assert rel_err(v, ref["com_vel"]).max() < 1e-4
    np.testing.assert_allclose(x, wa.dynamics.forward_kinematics(model, q, device=device), rtol=0, atol=1e-6)
    np.testing.assert_allclose(v, wa.dynamics.centre_of_mass_velocity(model, q, qd, device=device), rtol=0, atol=1e-6)


def test_batched_functions_read_no_scratch_they_have_not_written(model, rng, device, monkeypatch):
    """wa.dynamics' functions leave their scratch uninitialised: with it filled with NaN, each
    gives what it gives on zeroed scratch, to the last bit."""
    import warp as wp
    from warpanim.kernels import dynamics as K
    q, qd, qdd = random_states(model, N, rng)
    tau, xfrc = rng.normal(size=(N, model.nv)), rng.normal(scale=5.0, size=(N, model.nbody, 6))
    D = wa.dynamics
    calls = [lambda: D.inverse_dynamics(model, q, qd, qdd, xfrc=xfrc, device=device),
             lambda: D.mass_matrix(model, q, device=device),
             lambda: D.forward_dynamics(model, q, qd, tau, xfrc=xfrc, device=device),
             lambda: D.hybrid_dynamics(model, q, qd, qdd, xfrc=xfrc, device=device),
             lambda: D.forward_kinematics(model, q, device=device),
             lambda: D.centre_of_mass(model, q, device=device),
             lambda: D.centre_of_mass_velocity(model, q, qd, device=device),
             lambda: D.body_motion(model, q, qd, device=device)]
    make_data = K.make_data

    def filled(m, n, dev, zeroed=True):
        d = make_data(m, n, dev, zeroed=False)
        for a in vars(d).values():
            if isinstance(a, wp.array):
                a.fill_(a.dtype(*[np.nan] * a.dtype._length_))  # every component of scalars, vectors, matrices
        return d
    monkeypatch.setattr(K, "make_data", lambda m, n, dev, zeroed=True: make_data(m, n, dev, zeroed=True))
    want = [call() for call in calls]
    monkeypatch.setattr(K, "make_data", filled)
    for w, call in zip(want, calls):
        got = call()
        for a, b in zip(w if isinstance(w, tuple) else (w,), got if isinstance(got, tuple) else (got,)):
            np.testing.assert_array_equal(a, b)


def test_external_forces_match_xfrc_applied(model, rng, device):
    q, qd, qdd = random_states(model, N, rng)
    xfrc = rng.normal(scale=20.0, size=(N, model.nbody, 6))
    m = reference_model(model)
    tau = wa.dynamics.inverse_dynamics(model, q, qd, qdd, xfrc=xfrc, device=device)
    # MuJoCo: M qdd + c - passive = qfrc_applied + J^T xfrc. Find qfrc_applied by mj_forward's
    # consistency: the tau we return must reproduce qdd when applied beside xfrc.
    ref = mj_eval(m, q, qd, xfrc=xfrc, tau=tau)["qacc"]
    assert rel_err(ref, qdd).max() < 2e-3
    qdd2 = wa.dynamics.forward_dynamics(model, q, qd, tau, xfrc=xfrc, device=device)
    assert rel_err(qdd2, mj_eval(m, q, qd, xfrc=xfrc, tau=tau)["qacc"]).max() < 2e-3


def test_hybrid_dynamics_is_consistent_with_forward_dynamics(model, rng, device):
    q, qd, qdd = random_states(model, N, rng)
    xfrc = rng.normal(scale=10.0, size=(N, model.nbody, 6))
    qdd_h, tau_h = wa.dynamics.hybrid_dynamics(model, q, qd, qdd, xfrc=xfrc, device=device)
    free = [model.jnt_dofadr[j] + k for j in range(len(model.jnt_type)) if model.jnt_type[j] == 0 for k in range(6)]
    joints = np.setdiff1d(np.arange(model.nv), free)
    assert np.all(tau_h[:, free] == 0)
    np.testing.assert_array_equal(qdd_h[:, joints], qdd[:, joints].astype(np.float32))
    # MuJoCo, driven by the hybrid torques with the root unforced, must produce the same qdd
    ref = mj_eval(reference_model(model), q, qd, xfrc=xfrc, tau=tau_h)["qacc"]
    assert rel_err(qdd_h, ref).max() < 2e-3
    if not free:  # fixed base: hybrid is inverse dynamics
        tau = wa.dynamics.inverse_dynamics(model, q, qd, qdd, xfrc=xfrc, device=device)
        assert rel_err(tau_h, tau).max() < 1e-6


def test_unsupported_humanoid_falls_freely(humanoid, device):
    """Analytic: at rest, the hybrid root acceleration of an unsupported body is free fall (-g)."""
    q = humanoid.mj_model.qpos0[None]
    qdd_h, tau = wa.dynamics.hybrid_dynamics(humanoid, q, np.zeros((1, humanoid.nv)),
                                             np.zeros((1, humanoid.nv)), device=device)
    np.testing.assert_allclose(qdd_h[0, :3], humanoid.gravity, atol=1e-4)
    np.testing.assert_allclose(qdd_h[0, 3:6], 0, atol=1e-4)
    # with the joints held rigid, every joint carries no weight in free fall
    np.testing.assert_allclose(tau[0, 6:], 0, atol=1e-3)


@pytest.mark.parametrize("name", ["humanoid", "slider_pendulum", "two_free_bodies"])
def test_variants_match_mujoco_with_scaled_model(name, write_mjcf, rng, device):
    """Per-instance body scale, mass and strength; the reference is MuJoCo on a rescaled MjModel:
    lengths x s, masses x s^3, inertias x s^5, and the joints' passive parts on the scaled body's
    own length and time scales: armature, damping and stiffness x s^5, s^4.5, s^4 about hinges
    and balls, x s^3, s^2.5, s^2 along slides and a free joint's position (all x the mass scale)."""
    base = _load(name, write_mjcf)
    scale, mass = np.array([0.85, 1.0, 1.15]), np.array([1.2, 0.9, 1.0])
    ch = base.with_variants(body_scale=scale, mass_scale=mass, strength_scale=[0.5, 1.0, 2.0])
    assert ch.num_variants == 3
    q, qd, qdd = random_states(ch, 6, rng)
    tau = wa.dynamics.inverse_dynamics(ch, q, qd, qdd, device=device)
    M = wa.dynamics.mass_matrix(ch, q, device=device)
    vcom = wa.dynamics.centre_of_mass_velocity(ch, q, qd, device=device)
    np.testing.assert_allclose(ch.strength_pos[2], 2 * 1.15 ** 3 * base.strength_pos[0], rtol=1e-6)  # s^3 x strength
    for i in range(6):
        v = i % 3
        m = mujoco.MjModel.from_xml_path(base.source)
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        s, ms = scale[v], mass[v]
        for key in ("body_pos", "body_ipos", "jnt_pos"):
            getattr(m, key)[:] *= s
        m.body_mass[:] *= s**3 * ms
        m.body_inertia[:] *= s**5 * ms
        jt = m.jnt_type[m.dof_jntid]
        lin = (jt == mujoco.mjtJoint.mjJNT_SLIDE) | ((jt == mujoco.mjtJoint.mjJNT_FREE)
                                                    & (np.arange(m.nv) - m.jnt_dofadr[m.dof_jntid] < 3))
        m.dof_armature[:] *= np.where(lin, s**3, s**5) * ms
        m.dof_damping[:] *= np.where(lin, s**2.5, s**4.5) * ms
        m.jnt_stiffness[:] *= np.where(m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE, s**2, s**4) * ms
        mujoco.mj_setConst(m, mujoco.MjData(m))  # MuJoCo keeps a simple body's inertia from compile time
        ref = mj_eval(m, q[i:i + 1], qd[i:i + 1], qdd[i:i + 1])
        assert rel_err(tau[i:i + 1], ref["qfrc_inverse"]).max() < 1e-4
        assert rel_err(M[i:i + 1], ref["M"]).max() < 1e-4
        assert rel_err(vcom[i:i + 1], ref["com_vel"]).max() < 1e-4


def test_free_fall_and_momentum(device):
    """Analytic, no MuJoCo: a lone free body under gravity accelerates at g and spins torque-free."""
    ch = wa.load_character(_write_tmp("""<mujoco><worldbody><body name="b" pos="0 0 2">
        <freejoint/><inertial pos="0 0 0" mass="3" diaginertia="0.1 0.2 0.3"/></body></worldbody></mujoco>"""))
    w = np.array([1.0, 2.0, -0.5])
    q = np.array([[0, 0, 2, 1, 0, 0, 0]], float)
    qd = np.concatenate([[0.5, 0, 0], w])[None]
    qdd = wa.dynamics.forward_dynamics(ch, q, qd, np.zeros((1, 6)), device=device)[0]
    np.testing.assert_allclose(qdd[:3], [0, 0, -9.81], atol=1e-5)
    I = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(qdd[3:], -np.cross(w, I * w) / I, rtol=1e-5)  # Euler's equations


def _write_tmp(text):
    import tempfile
    f = tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False)
    f.write(text)
    f.close()
    return f.name


@pytest.mark.parametrize("fn, args, msg", [
    ("inverse_dynamics", lambda ch: (np.zeros(ch.nq), np.zeros((1, ch.nv)), np.zeros((1, ch.nv))), r"q\[None\]"),
    ("inverse_dynamics", lambda ch: (np.zeros((2, ch.nq)), np.zeros((3, ch.nv)), np.zeros((2, ch.nv))),
     r"qd must have shape \[2, 36\], got \[3, 36\]"),
    ("mass_matrix", lambda ch: (np.zeros((2, ch.nq + 1)),), r"q must have shape \[N, 37\]"),
    ("forward_dynamics", lambda ch: (np.zeros((1, ch.nq)), np.zeros((1, ch.nv)), np.zeros((1, 5))),
     r"tau must have shape"),
    ("forward_kinematics", lambda ch: (np.full((1, ch.nq), "a"),), r"numeric"),
])
def test_bad_shapes_are_clear_errors(humanoid, fn, args, msg, device):
    with pytest.raises(ValueError, match=msg):
        getattr(wa.dynamics, fn)(humanoid, *args(humanoid), device=device)


def test_bad_xfrc_and_character(humanoid, device):
    q = humanoid.mj_model.qpos0[None]
    z = np.zeros((1, humanoid.nv))
    with pytest.raises(ValueError, match=r"xfrc must have shape \[1, 15, 6\]"):
        wa.dynamics.inverse_dynamics(humanoid, q, z, z, xfrc=np.zeros((1, 16, 6)), device=device)
    with pytest.raises(TypeError, match="expected a Character"):
        wa.dynamics.mass_matrix("humanoid", q, device=device)
    with pytest.raises(ValueError, match="unknown device"):
        wa.dynamics.mass_matrix(humanoid, q, device="tpu:7")


def test_set_down_puts_the_lowest_geom_point_at_the_asked_depth(humanoid, rng, device):
    """Perturbed, lifted and sunk humanoid poses set down 0.5 mm deep: the lowest point of any geom,
    computed by MuJoCo's kinematics (box corners, capsule and sphere bottoms), is 0.5 mm below 0."""
    q = np.repeat(humanoid.rest_pose(), 6, 0)
    q[:, 7:] += rng.normal(0.0, 0.1, (6, humanoid.nq - 7))
    q[:, 2] += rng.uniform(-0.2, 0.3, 6)
    down = wa.dynamics.set_down(humanoid, q, depth=5e-4, device=device)
    m = humanoid.mj_model
    d = mujoco.MjData(m)
    for qi, di in zip(q, down):
        assert np.array_equal(qi[[0, 1] + list(range(3, humanoid.nq))], di[[0, 1] + list(range(3, humanoid.nq))])
        d.qpos[:] = di
        mujoco.mj_kinematics(m, d)
        low = np.inf
        for g in range(m.ngeom):
            R, c, size = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], m.geom_size[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                corners = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * size
                low = min(low, (c + corners @ R.T)[:, 2].min())
            elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
                low = min(low, c[2] - abs(R[2, 2]) * size[1] - size[0])
            elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
                low = min(low, c[2] - size[0])
        assert low == pytest.approx(-5e-4, abs=2e-5)


def _poses(humanoid, rng, n):
    """Perturbed humanoid poses with random root orientations and heights."""
    q = np.repeat(humanoid.rest_pose(), n, 0)
    q[:, 7:] += rng.normal(0.0, 0.2, (n, humanoid.nq - 7))
    quat = rng.normal(0.0, 1.0, (n, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q[:, :3] += rng.uniform(-0.5, 0.5, (n, 3))
    return q


def test_zmp_at_rest_is_the_centre_of_mass_projection(humanoid, rng, device):
    """qd = qdd = 0: the ZMP is where MuJoCo (float64) puts the centre of mass, whatever the pose."""
    q = _poses(humanoid, rng, 8)
    zero = np.zeros((8, humanoid.nv))
    p = wa.dynamics.zmp(humanoid, q, zero, zero, ground_z=0.1, device=device)
    m, d = humanoid.mj_model, mujoco.MjData(humanoid.mj_model)
    for qi, pi in zip(q, p):
        d.qpos[:] = qi
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(pi, d.subtree_com[1, :2], atol=2e-5)


def test_zmp_of_a_rigid_translation_is_the_pendulum_formula(humanoid, rng, device):
    """The whole body translating (root linear velocity and acceleration, nothing rotating): no
    angular momentum changes, so the ZMP is c - (c_z - ground_z) a_xy / (a_z + g) exactly."""
    n = 8
    q = _poses(humanoid, rng, n)
    qd, qdd = np.zeros((n, humanoid.nv)), np.zeros((n, humanoid.nv))
    qd[:, :3] = rng.normal(0.0, 1.0, (n, 3))
    a = rng.uniform(-3.0, 3.0, (n, 3))
    qdd[:, :3] = a
    p = wa.dynamics.zmp(humanoid, q, qd, qdd, ground_z=-0.05, device=device)
    m, d = humanoid.mj_model, mujoco.MjData(humanoid.mj_model)
    for qi, ai, pi in zip(q, a, p):
        d.qpos[:] = qi
        mujoco.mj_forward(m, d)
        c = d.subtree_com[1]
        want = c[:2] - (c[2] + 0.05) * ai[:2] / (ai[2] + 9.81)
        np.testing.assert_allclose(pi, want, atol=1e-4)


def test_zmp_needs_a_free_root(write_mjcf):
    ch = wa.load_character(write_mjcf(HANDWRITTEN["ball_arm"]))
    with pytest.raises(ValueError, match="no free root"):
        wa.dynamics.zmp(ch, ch.rest_pose(), np.zeros((1, ch.nv)), np.zeros((1, ch.nv)))
