"""Loading characters: the built-in humanoid, ball joints as hinges, variants, clear refusals."""

import mujoco
import numpy as np
import pytest

import warpanim as wa
from mjref import mj_eval, random_states, rel_err
from warpanim.characters import make_humanoid


def test_shipped_humanoid_is_what_the_generator_writes():
    assert make_humanoid.PATH.read_text() == make_humanoid.build()


def test_humanoid_anthropometry(humanoid):
    ch = humanoid
    m = ch.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert abs(ch.body_mass[0].sum() - 70.0) < 1e-6
    top = max(d.geom_xpos[g, 2] + m.geom_size[g, 0] for g in range(m.ngeom) if m.geom_type[g] == 2)
    assert 1.70 < top < 1.80  # stature, head sphere
    feet = [g for g in range(m.ngeom) if m.geom(g).name.startswith(("heel_", "toe_"))]
    assert len(feet) == 4
    soles = [d.geom_xpos[g, 2] - m.geom_size[g, 2] for g in feet]
    np.testing.assert_allclose(soles, 0, atol=1e-5)
    assert 0.95 < d.subtree_com[1, 2] < 1.02  # CoM near 56-58 % of stature
    # de Leva (1996) segment mass fractions, e.g. thigh 14.16 %, shank 4.33 %, foot 1.37 %
    mass = dict(zip(ch.body_names, ch.body_mass[0, 1:]))
    for body, frac in [("thigh_l", 0.1416), ("shin_r", 0.0433), ("foot_l", 0.0137), ("head", 0.0694)]:
        assert mass[body] == pytest.approx(frac * 70, rel=1e-6)
    assert mass["thigh_l"] == mass["thigh_r"]


def test_humanoid_dofs_ranges_and_strength(humanoid):
    ch = humanoid
    assert (ch.nq, ch.nv) == (37, 36)
    assert ch.dof_names[:6] == ["root_x", "root_y", "root_z", "root_rx", "root_ry", "root_rz"]
    for side in "lr":
        for dof in ("hip_flex", "hip_abd", "hip_rot", "knee_flex", "knee_rot", "ankle_flex", "ankle_inv",
                    "shoulder_flex", "shoulder_abd", "shoulder_rot", "elbow_flex", "elbow_pron"):
            assert f"{dof}_{side}" in ch.dof_names
    knee = ch.dof_index("knee_flex_l")
    np.testing.assert_allclose(ch.dof_range[knee], np.radians([-5, 150]))  # with 5 deg hyperextension
    assert (ch.strength_pos[0, knee], ch.strength_neg[0, knee]) == (140, 260)  # flexors, extensors
    assert np.all(ch.strength_pos[0, 6:] > 0) and np.all(ch.strength_neg[0, 6:] > 0)
    assert np.all(ch.strength_pos[0, :6] == 0)  # the root is unactuated
    assert ch.free_root


def test_mirrored_sides_move_alike(humanoid):
    """Positive hip flexion lifts both knees forward; positive abduction moves each leg outward."""
    q = np.tile(humanoid.mj_model.qpos0, (2, 1))
    q[0, 7 + humanoid.dof_index("hip_flex_l") - 6] = q[0, 7 + humanoid.dof_index("hip_flex_r") - 6] = 0.5
    q[1, 7 + humanoid.dof_index("hip_abd_l") - 6] = q[1, 7 + humanoid.dof_index("hip_abd_r") - 6] = 0.3
    x = wa.dynamics.forward_kinematics(humanoid, q, device="cpu")
    shin_l, shin_r = humanoid.body_names.index("shin_l"), humanoid.body_names.index("shin_r")
    assert x[0, shin_l, 0] > 0.1 and x[0, shin_r, 0] > 0.1
    assert x[1, shin_l, 1] > 0.15 and x[1, shin_r, 1] < -0.15


def test_support_points_of_feet(humanoid):
    names = humanoid.support_point_names
    for side in "lr":
        for part in ("heel", "toe"):
            assert all(f"foot_{side}/{part}_{side}/{k}" in names for k in range(8))
    assert "head/head/0" in names and "torso/trunk/7" in names
    # bottom corners (k < 4) of the foot boxes lie on the sole plane in the standing pose
    x = wa.dynamics.forward_kinematics(humanoid, humanoid.mj_model.qpos0[None], device="cpu")[0]
    for k, name in enumerate(names):
        if name.startswith("foot_l/heel_l/") and int(name[-1]) < 4:
            b = humanoid.support_body[k] - 1
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, x[b, 3:].astype(float))
            p = x[b, :3] + R.reshape(3, 3) @ humanoid.support_pos[0, k]
            assert abs(p[2]) < 1e-5


BALL = """<mujoco><worldbody>
  <body name="upper" pos="0 0 1.5"><joint name="shoulder" type="ball" pos="0 0 .02" range="0 90" damping="0.4" armature="0.02"/>
    <geom type="capsule" fromto="0 0 0 0 0 -.3" size=".04" mass="2"/>
    <body name="lower" pos="0 0 -.3"><joint name="elbow" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 .25 0 0" size=".03" mass="1.2"/></body></body>
</worldbody><actuator><motor joint="shoulder" gear="10 20 30" ctrlrange="-1 2"/></actuator></mujoco>"""

HINGES = BALL.replace(
    '<joint name="shoulder" type="ball" pos="0 0 .02" range="0 90" damping="0.4" armature="0.02"/>',
    "".join(f'<joint name="s{a}" axis="{ax}" pos="0 0 .02" range="-90 90" damping="0.4" armature="0.02"/>'
            for a, ax in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1"))))
HINGES = HINGES[:HINGES.index("<actuator>")] + "</mujoco>"


def test_ball_joint_becomes_three_hinges(write_mjcf, rng):
    ch = wa.load_character(write_mjcf(BALL))
    assert ch.dof_names == ["shoulder_x", "shoulder_y", "shoulder_z", "elbow"]
    assert (ch.nq, ch.nv) == (4, 4)
    np.testing.assert_allclose(ch.dof_range[:3], np.radians([[-90, 90]] * 3))
    np.testing.assert_allclose(ch.strength_pos[0], [20, 40, 60, 0])
    np.testing.assert_allclose(ch.strength_neg[0], [10, 20, 30, 0])
    # the reference: MuJoCo on the same arm written by hand with three hinges
    ref_model = mujoco.MjModel.from_xml_string(HINGES)
    ref_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    q, qd, qdd = random_states(ch, 8, rng)
    tau = wa.dynamics.inverse_dynamics(ch, q, qd, qdd, device="cpu")
    assert rel_err(tau, mj_eval(ref_model, q, qd, qdd)["qfrc_inverse"]).max() < 1e-4


def test_support_sites_override_geoms(write_mjcf):
    ch = wa.load_character(write_mjcf("""<mujoco><worldbody><body name="b" pos="0 0 1"><freejoint/>
        <geom type="box" size=".1 .1 .1" mass="1"/><site name="support_heel" pos="-.1 0 -.1"/>
        <site name="support_toe" pos=".1 0 -.1"/><site name="marker"/></body></worldbody></mujoco>"""))
    assert ch.support_point_names == ["support_heel", "support_toe"]
    np.testing.assert_allclose(ch.support_pos[0], [[-.1, 0, -.1], [.1, 0, -.1]])


def test_variants_validation(humanoid):
    assert humanoid.with_variants(body_scale=[0.9, 1.1]).num_variants == 2
    with pytest.raises(ValueError, match="one common length"):
        humanoid.with_variants(body_scale=[0.9, 1.1], mass_scale=[1, 1, 1])
    with pytest.raises(ValueError, match="positive"):
        humanoid.with_variants(strength_scale=[0.0])


def test_dof_index_errors(humanoid):
    assert humanoid.dof_index("knee_flex_l") == humanoid.dof_names.index("knee_flex_l")
    with pytest.raises(KeyError, match="did you mean knee_flex_l"):
        humanoid.dof_index("knee_flx_l")
    with pytest.raises(IndexError, match="out of range"):
        humanoid.dof_index(36)


def test_qpos_column_is_mujocos(humanoid):
    """Each hinge's column of q is MuJoCo's qposadr of the joint of that name; the free root's DOFs have none."""
    m = humanoid.mj_model
    hinges = [d for d in humanoid.dof_names if not d.startswith("root_")]
    assert len(hinges) == humanoid.nv - 6
    for d in hinges:
        assert humanoid.qpos_column(d) == m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, d)]
        assert humanoid.qpos_column(humanoid.dof_index(d)) == humanoid.qpos_column(d)
    with pytest.raises(ValueError, match="free root"):
        humanoid.qpos_column("root_x")


W = '<mujoco>{opt}<worldbody><body name="a" pos="0 0 1"><joint name="j" axis="0 1 0" {jattr}/>' \
    '<geom name="g" size=".1" mass="1"/>{inner}</body></worldbody>{extra}</mujoco>'


@pytest.mark.parametrize("kw, match", [
    (dict(extra='<tendon><fixed name="tt"><joint joint="j" coef="1"/></fixed></tendon>'), r":1: tendon 'tt'"),
    (dict(inner='<body name="c"><joint name="k"/><geom size=".1"/></body>',
          extra='<equality><joint name="eq" joint1="j" joint2="k"/></equality>'), r"equality constraint 'eq'"),
    (dict(jattr='frictionloss="0.1"'), "frictionloss on joint 'j'"),
    (dict(opt='<option density="1.2"/>'), "fluid forces"),
    (dict(extra='<actuator><motor name="mm" joint="j"/></actuator>'), "actuator 'mm' has no limit"),
    (dict(inner='<site name="s"/>', extra='<actuator><motor name="ms" site="s" ctrlrange="-1 1"/></actuator>'),
     "actuator 'ms' .transmission other than a joint"),
])
def test_unsupported_elements_are_refused(write_mjcf, kw, match):
    text = W.format(**{"opt": "", "jattr": "", "inner": "", "extra": "", **kw})
    with pytest.raises(wa.CharacterError, match=match):
        wa.load_character(write_mjcf(text))


def test_gravcomp_refused_with_line(write_mjcf):
    text = '<mujoco>\n<worldbody>\n<body name="a" gravcomp="1">\n<joint/><geom size=".1"/></body>\n</worldbody></mujoco>'
    with pytest.raises(wa.CharacterError, match=r"model.xml:3: gravcomp on body 'a'"):
        wa.load_character(write_mjcf(text))


def test_missing_file_and_malformed_xml(write_mjcf):
    with pytest.raises(wa.CharacterError, match=r"nope.xml: no such file \(built-in characters: humanoid\)"):
        wa.load_character("nope.xml")
    bad = write_mjcf("<mujoco>\n<worldbody>\n<body><geom size='.1'/>\n</worldbody></mujoco>")
    with pytest.raises(wa.CharacterError, match=r"model.xml:3: MuJoCo could not compile the MJCF: .*MISMATCHED_ELEMENT"):
        wa.load_character(bad)
    with pytest.raises(wa.CharacterError, match=r"model.xml:1: .*unrecognized attribute: 'wobble'"):
        wa.load_character(write_mjcf('<mujoco><worldbody><body wobble="1"/></worldbody></mujoco>'))


def test_a_variants_device_model_is_gathered_as_uploaded(humanoid, device):
    """Character.variant(rows) gets its device model gathered on the device from its source's:
    every array and number of it is what uploading the variant's own host arrays gives, to the
    bit; a character made from it with fresh device models uploads its own."""
    import dataclasses

    import warp as wp
    from warpanim.kernels.dynamics import Model, make_model
    ch = humanoid.with_variants(body_scale=np.linspace(0.85, 1.15, 7), strength_scale=np.linspace(0.5, 2.0, 7))
    v = ch.variant([3, 0, 6, 6, 2, 9])
    gathered, uploaded = v.device_model(device), make_model(v, device)
    assert gathered.nvariant == 6
    for name in Model.vars:
        a, b = getattr(gathered, name), getattr(uploaded, name)
        if isinstance(a, wp.array):
            assert a.shape == b.shape and np.array_equal(a.numpy(), b.numpy()), name
        else:
            assert str(a) == str(b), name
    heavier = dataclasses.replace(v, body_mass=v.body_mass * 2, _device_models={})
    assert np.array_equal(heavier.device_model(device).body_mass.numpy(), 2 * uploaded.body_mass.numpy())
