"""The character model: an MJCF file compiled by MuJoCo, turned into warpanim's immutable model.

``load_character(path | "humanoid")`` parses the MJCF with ``mujoco.MjSpec``, rewrites each
ball joint as three hinges, compiles it with MuJoCo (so masses and inertias are exactly
MuJoCo's) and copies what warpanim needs into read-only numpy arrays. ``Character.device_model``
uploads those arrays once per device (``kernels.dynamics.Model``).

Ball joints: a ball joint ``J`` becomes hinges ``J_x``, ``J_y``, ``J_z`` about the body's
x, y, z axes at the joint's anchor, applied in that order (intrinsic XYZ Euler angles).
q then holds three angles (rad) instead of a unit quaternion (nq drops by one per ball joint),
and qd the three Euler-angle rates instead of the local angular velocity; nv is unchanged.
Each hinge gets the ball's cone range r as [-r, r], and its stiffness, damping and armature.
A motor on a ball joint becomes one motor per hinge with gear[0], gear[1], gear[2].

Per-instance variation: body dimensions, masses and muscle strength are stored per *variant*
(leading axis V); instance i uses variant ``i % V``. ``Character.with_variants`` makes them.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re
import threading

import mujoco
import numpy as np

FREE, BALL, SLIDE, HINGE = (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL),
                            int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
BUILTIN = {"humanoid": pathlib.Path(__file__).with_name("characters") / "humanoid.xml"}
_UPLOAD = threading.RLock()  # guards the upload of a character's model to a device (Character.device_model)


class CharacterError(ValueError):
    """An MJCF file that warpanim cannot load: names the file, the line where known, and the element."""

    def __init__(self, source: str, message: str, line: int | None = None):
        self.source, self.line = source, line
        where = f"{source}:{line}" if line else source
        super().__init__(f"{where}: {message}")


def _line_of(text: str | None, tag: str, name: str | None) -> int | None:
    """Best-effort line number of element ``<tag name="name"`` in the MJCF text."""
    if not text:
        return None
    pat = rf"<{tag}\b[^>]*\bname\s*=\s*[\"']{re.escape(name)}[\"']" if name else rf"<{tag}\b"
    m = re.search(pat, text)
    return text.count("\n", 0, m.start()) + 1 if m else None


def _expand_ball_joints(spec: mujoco.MjSpec, source: str, text: str | None) -> None:
    """Replace every ball joint by three hinges (x, y, z) at the same anchor, in place."""
    balls = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_BALL]
    for j in balls:
        body = j.parent
        if body.joints[-1].name != j.name or j.name == "":
            raise CharacterError(source, f"ball joint '{j.name}' of body '{body.name}' must be named and be "
                                 "the last joint of its body to be rewritten as three hinges",
                                 _line_of(text, "joint", j.name))
        name, r = j.name, float(j.range[1])
        props = dict(pos=np.array(j.pos), stiffness=j.stiffness, springref=j.springref, damping=j.damping,
                     armature=j.armature, frictionloss=j.frictionloss, limited=j.limited,
                     range=np.array([-r, r]))
        j.name, j.type, j.axis = f"{name}_x", mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0]
        j.range = props["range"]
        for axis, suffix in (([0, 1, 0], "y"), ([0, 0, 1], "z")):
            body.add_joint(name=f"{name}_{suffix}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, **props)
        for a in list(spec.actuators):
            if a.target == name:
                gear = np.array(a.gear)
                a.target, a.gear = f"{name}_x", [gear[0], 0, 0, 0, 0, 0]
                for k, suffix in ((1, "y"), (2, "z")):
                    spec.add_actuator(name=f"{a.name or name}_{suffix}", target=f"{name}_{suffix}",
                                      trntype=a.trntype, gaintype=a.gaintype, gainprm=a.gainprm,
                                      biastype=a.biastype, biasprm=a.biasprm, gear=[gear[k], 0, 0, 0, 0, 0],
                                      ctrllimited=a.ctrllimited, ctrlrange=a.ctrlrange,
                                      forcelimited=a.forcelimited, forcerange=a.forcerange)


def _refuse_unsupported(m: mujoco.MjModel, source: str, text: str | None) -> None:
    """Raise CharacterError for anything that changes the dynamics and that warpanim does not model."""

    def name(obj, i):
        return mujoco.mj_id2name(m, obj, i) or f"#{i}"

    def fail(what, tag, nm, allowed):
        raise CharacterError(source, f"{what} is not supported ({allowed})", _line_of(text, tag, nm))

    O = mujoco.mjtObj
    if m.ntendon:
        n = name(O.mjOBJ_TENDON, 0)
        fail(f"tendon '{n}'", "(?:fixed|spatial)", n, "characters are trees of rigid bodies; remove tendons")
    if m.neq:
        n = name(O.mjOBJ_EQUALITY, 0)
        fail(f"equality constraint '{n}'", "(?:connect|weld|joint|tendon|flex|distance)", n,
             "characters are trees of rigid bodies without loops; remove <equality>")
    if m.nflex:
        fail("a flex (deformable) element", "flex", None, "only rigid bodies")
    for j in range(m.njnt):
        jn, b = name(O.mjOBJ_JOINT, j), m.jnt_bodyid[j]
        if m.jnt_type[j] == FREE and (m.body_parentid[b] != 0 or m.body_jntnum[b] != 1):
            fail(f"free joint '{jn}' in body '{name(O.mjOBJ_BODY, b)}'", "(?:joint|freejoint)", jn,
                 "a free joint must be the only joint of a child of <worldbody>: the floating base")
        if m.jnt_type[j] == FREE and m.jnt_stiffness[j] != 0:
            fail(f"stiffness on free joint '{jn}'", "(?:joint|freejoint)", jn, "springs act on hinge and slide joints")
        if np.any(m.jnt_stiffnesspoly[j] != 0) or np.any(m.jnt_springyield[j] != 0):
            fail(f"nonlinear or yielding spring on joint '{jn}'", "joint", jn, "only linear stiffness about springref")
    for k in range(m.nv):
        jn = name(O.mjOBJ_JOINT, m.dof_jntid[k])
        if m.dof_frictionloss[k] != 0:
            fail(f"frictionloss on joint '{jn}'", "joint", jn, "use damping for joint friction")
        if np.any(m.dof_dampingpoly[k] != 0):
            fail(f"nonlinear damping on joint '{jn}'", "joint", jn, "only linear damping")
    for b in range(m.nbody):
        if m.body_gravcomp[b] != 0:
            n = name(O.mjOBJ_BODY, b)
            fail(f"gravcomp on body '{n}'", "body", n, "characters carry their own weight")
    if m.opt.density != 0 or m.opt.viscosity != 0:
        fail("fluid forces (option density/viscosity)", "option", None, "set density and viscosity to 0")
    for a in range(m.nu):
        an = name(O.mjOBJ_ACTUATOR, a)
        if int(m.actuator_trntype[a]) not in (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT)):
            fail(f"actuator '{an}' (transmission other than a joint)", "(?:motor|general|position|velocity)", an,
                 "actuators drive one hinge or slide joint; they define that DOF's muscle strength")
        j = m.actuator_trnid[a, 0]
        if m.jnt_type[j] == FREE:
            fail(f"actuator '{an}' on the free joint", "(?:motor|general)", an, "the floating base is unactuated")


def _strength(m: mujoco.MjModel, source: str, text: str | None) -> tuple[np.ndarray, np.ndarray]:
    """Peak muscle torque per DOF in the positive and negative direction (N m or N, both >= 0)."""
    pos, neg = np.zeros(m.nv), np.zeros(m.nv)
    for a in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
        gear = m.actuator_gear[a, 0]
        is_motor = (int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
                    and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE))
        if is_motor and m.actuator_ctrllimited[a]:
            lo, hi = m.actuator_ctrlrange[a] * m.actuator_gainprm[a, 0]
            if m.actuator_forcelimited[a]:
                lo, hi = np.clip([lo, hi], *m.actuator_forcerange[a])
        elif m.actuator_forcelimited[a]:
            lo, hi = m.actuator_forcerange[a]
        else:
            raise CharacterError(source, f"actuator '{name}' has no limit: a motor needs ctrlrange (or "
                                 "forcerange), any other actuator forcerange, to define muscle strength",
                                 _line_of(text, "(?:motor|general|position|velocity)", name))
        t = np.sort([gear * lo, gear * hi])
        dof = m.jnt_dofadr[m.actuator_trnid[a, 0]]
        pos[dof] += max(t[1], 0.0)
        neg[dof] += max(-t[0], 0.0)
    return pos, neg


def _support_points(m: mujoco.MjModel):
    """Support points: MJCF sites named ``support*`` if any, else the vertices of the contact geoms.

    Returns names, body index, local position (m) and radius (m): the world point is the body
    frame applied to the local position, moved down by the radius (the lowest point of a sphere).
    """
    name = lambda obj, i: mujoco.mj_id2name(m, obj, i)  # noqa: E731
    sites = [s for s in range(m.nsite) if (name(mujoco.mjtObj.mjOBJ_SITE, s) or "").startswith("support")]
    if sites:
        pts = [(name(mujoco.mjtObj.mjOBJ_SITE, s), m.site_bodyid[s], m.site_pos[s], 0.0) for s in sites]
    else:
        pts = []
        for g in range(m.ngeom):
            b = m.geom_bodyid[g]
            if b == 0 or (m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0):
                continue
            gname = name(mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g - m.body_geomadr[b]}"
            R, p, size, t = _rot(m.geom_quat[g]), m.geom_pos[g], m.geom_size[g], int(m.geom_type[g])
            if t == int(mujoco.mjtGeom.mjGEOM_SPHERE):
                local, radius = [np.zeros(3)], size[0]
            elif t == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                local, radius = [np.array([0, 0, -size[1]]), np.array([0, 0, size[1]])], size[0]
            else:  # boxes: corners; other shapes: corners of MuJoCo's bounding box of the geom
                c, h = (np.zeros(3), size[:3]) if t == int(mujoco.mjtGeom.mjGEOM_BOX) else np.split(m.geom_aabb[g], 2)
                local = [c + h * np.array([1 if k & 1 else -1, 1 if k & 2 else -1, 1 if k & 4 else -1])
                         for k in range(8)]
                radius = 0.0
            for k, v in enumerate(local):
                pts.append((f"{name(mujoco.mjtObj.mjOBJ_BODY, b)}/{gname}/{k}", b, p + R @ v, radius))
    if not pts:
        return [], np.zeros(0, np.int32), np.zeros((0, 3)), np.zeros(0)
    names, body, pos, radius = zip(*pts)
    return list(names), np.array(body, np.int32), np.array(pos), np.array(radius)


def _rot(q):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float))
    return R.reshape(3, 3)


class _Gathered(dict):
    """The device models of a Character.variant, by device: each gathered on the device from the
    source character's (kernels/dynamics.py, gather_model) when first asked for, not uploaded
    from the variant's host arrays (at 65,536 rows, tens of ms per tick of a sweep whose rows
    change). A character made from the variant with ``_device_models={}`` uploads its own."""

    def __init__(self, source: "Character", variants: np.ndarray):
        super().__init__()
        self.source, self.variants = source, variants


def _frozen(a, dtype=None):
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Character:
    """Immutable character model, MuJoCo's layout. Body arrays include the world body at index 0.

    Units: m, kg, kg m^2, rad (slide joints: m), N m (slide joints: N). Variant arrays have a
    leading axis V (``num_variants``); instance i of a batch uses variant ``i % V``.
    """

    name: str
    source: str
    mj_model: mujoco.MjModel            # the compiled model, same q layout: the reference for tests
    nq: int
    nv: int
    body_names: list[str]               # MJCF bodies, world excluded (the order of forward_kinematics)
    joint_names: list[str]
    dof_names: list[str]                # one per velocity DOF, MuJoCo order
    body_parent: np.ndarray             # [nbody+1] int, world = 0, parent index < child index
    body_root: np.ndarray               # [nbody+1] int, the child of the world that roots each body's tree
    body_jntadr: np.ndarray
    body_jntnum: np.ndarray
    body_quat: np.ndarray               # [nbody+1, 4] wxyz, frame in the parent frame
    body_iquat: np.ndarray              # [nbody+1, 4] wxyz, principal inertia frame in the body frame
    body_pos: np.ndarray                # [V, nbody+1, 3] frame position in the parent frame, m
    body_ipos: np.ndarray               # [V, nbody+1, 3] centre of mass in the body frame, m
    body_mass: np.ndarray               # [V, nbody+1] kg
    body_inertia: np.ndarray            # [V, nbody+1, 3] principal inertia, kg m^2
    jnt_type: np.ndarray                # [njnt] FREE, SLIDE or HINGE
    jnt_qposadr: np.ndarray
    jnt_dofadr: np.ndarray
    jnt_pos: np.ndarray                 # [V, njnt, 3] anchor in the body frame, m
    jnt_axis: np.ndarray                # [njnt, 3] unit axis in the body frame
    jnt_stiffness: np.ndarray           # [V, njnt] N m / rad (N / m)
    dof_body: np.ndarray                # [nv]
    dof_jnt: np.ndarray                 # [nv]
    dof_parent: np.ndarray              # [nv] previous DOF on the path to the world, -1 at a root
    dof_armature: np.ndarray            # [V, nv] kg m^2 (kg)
    dof_damping: np.ndarray             # [V, nv] N m s / rad (N s / m)
    dof_range: np.ndarray               # [nv, 2] joint range, rad (m); +-inf where unlimited
    qpos0: np.ndarray                   # [nq] reference configuration (hinge/slide zero offset)
    qpos_spring: np.ndarray             # [nq] spring reference (springref)
    gravity: np.ndarray                 # [3] m/s^2
    strength_pos: np.ndarray            # [V, nv] peak muscle torque in the + direction, >= 0
    strength_neg: np.ndarray            # [V, nv] peak muscle torque in the - direction, >= 0
    support_point_names: list[str]
    support_body: np.ndarray            # [nsp] body index
    support_pos: np.ndarray             # [V, nsp, 3] in the body frame, m
    support_radius: np.ndarray          # [V, nsp] m
    support_groups: dict = dataclasses.field(default_factory=dict)  # name -> bodies / point patterns
    body_scale: np.ndarray = dataclasses.field(default_factory=lambda: np.ones(1))  # [V] uniform scale per variant
    _device_models: dict = dataclasses.field(default_factory=dict, repr=False)
    _unscaled: "Character | None" = dataclasses.field(default=None, repr=False)  # see unscaled()

    @property
    def nbody(self) -> int:
        """Number of bodies, world excluded."""
        return len(self.body_names)

    @property
    def num_variants(self) -> int:
        return self.body_mass.shape[0]

    @property
    def free_root(self) -> bool:
        """Whether the first tree has a floating base (a free joint)."""
        return bool(len(self.jnt_type) and self.jnt_type[0] == FREE)

    def unscaled(self) -> "Character":
        """The character of one variant that this one's variants were made from by
        with_variants, as it was: at body scale 1, to the last bit (itself if it was not made so).
        Scaling a variant back by 1 / s would not give it: x s / s differs from x in its last
        bits, and after float32's rounding, by up to 1e-7 relative, which changed what was
        computed from it (a walk's plan) with the scale of the crowd's first variant."""
        return self._unscaled or self

    def variant(self, v) -> "Character":
        """Variant v alone, as a character of one variant; or, for an array v [n], a character
        whose variant k is variant v[k] (for the instances that use them)."""
        per_variant = ("body_pos", "body_ipos", "body_mass", "body_inertia", "jnt_pos", "jnt_stiffness",
                       "dof_armature", "dof_damping", "strength_pos", "strength_neg", "support_pos",
                       "support_radius", "body_scale")
        idx = np.atleast_1d(np.asarray(v, int)) % self.num_variants
        out = {k: getattr(self, k)[idx] for k in per_variant}  # fancy indexing: fresh arrays
        for a in out.values():
            a.setflags(write=False)
        return dataclasses.replace(self, _device_models=_Gathered(self, idx), **out)

    def support_group(self, name: str) -> np.ndarray:
        """Indices of the support points a group names: a group of ``<model>.groups.toml``
        beside the MJCF (a list of body names and point patterns), a body (all its points),
        a point, or an fnmatch pattern over point names ("foot_l/heel_l/*")."""
        import fnmatch
        members = self.support_groups.get(name, [name])
        idx = set()
        for m in members:
            if m in self.body_names:
                idx |= {k for k, b in enumerate(self.support_body) if b == self.body_names.index(m) + 1}
            else:
                idx |= {k for k, p in enumerate(self.support_point_names) if fnmatch.fnmatchcase(p, m)}
        if not idx:
            groups = ", ".join(sorted(self.support_groups)) or "none"
            raise KeyError(f"character '{self.name}': support group '{name}' names no support point "
                           f"(groups: {groups}; or a body name, a point name or a pattern)")
        return np.array(sorted(idx), np.int32)

    def rest_pose(self) -> np.ndarray:
        """q [V, nq] of the MJCF's reference pose for each variant: qpos0, with each free root
        at its (scaled) body position and orientation."""
        q = np.tile(self.mj_model.qpos0, (self.num_variants, 1))
        for j, t in enumerate(self.jnt_type):
            if t == FREE:
                a, b = self.jnt_qposadr[j], self.mj_model.jnt_bodyid[j]
                q[:, a:a + 3] = self.body_pos[:, b]
                q[:, a + 3:a + 7] = self.body_quat[b]
        return q

    def dof_index(self, dof: str | int) -> int:
        """Index of a velocity DOF given by name or index; a clear error otherwise."""
        if isinstance(dof, (int, np.integer)):
            if not 0 <= dof < self.nv:
                raise IndexError(f"DOF index {dof} out of range 0..{self.nv - 1} for character '{self.name}'")
            return int(dof)
        try:
            return self.dof_names.index(dof)
        except ValueError:
            import difflib
            close = difflib.get_close_matches(dof, self.dof_names, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise KeyError(f"character '{self.name}' has no DOF '{dof}'{hint}") from None

    def qpos_column(self, dof: str | int) -> int:
        """The column of q (qpos) that holds a hinge or slide DOF, given by name or index; a
        clear error for a DOF of the free root, which has no column of its own."""
        k = self.dof_index(dof)
        j = self.dof_jnt[k]
        if self.jnt_type[j] == FREE:
            raise ValueError(f"character '{self.name}': DOF '{self.dof_names[k]}' belongs to the free root, "
                             f"whose q columns are position and quaternion (0..6), not one per DOF")
        return int(self.jnt_qposadr[j])

    def with_variants(self, body_scale=None, mass_scale=None, strength_scale=None) -> "Character":
        """A character with V variants, V the common length of the given per-variant arrays.

        body_scale s scales every length (segment, joint anchor, contact point) by s and, at
        equal density, masses by s^3 and inertias by s^5, and muscle strength (joint torque) by
        s^3: a muscle's force grows with its cross-section (s^2), its moment arm with s. (Gravity's
        torques grow by s^4, so a larger body is still a little weaker for its weight, as people
        are.) Its joints' passive parts scale so that they act on the scaled body as on the
        unscaled one on its own length and time scales (s, sqrt(s)): rotational armature by s^5
        (as inertias), damping by s^4.5 and stiffness by s^4; translational ones (slide joints,
        a free joint's position) by s^3, s^2.5 and s^2. Its contact stiffness and damping scale
        too (ContactParams). mass_scale scales masses, inertias and the joints' passive parts;
        strength_scale scales muscle strength on top.
        Each is a scalar or an array of shape [V].
        """
        arrays = [np.atleast_1d(np.asarray(a, float)) for a in (body_scale, mass_scale, strength_scale)
                  if a is not None]
        V = max((len(a) for a in arrays), default=1)
        if any(len(a) not in (1, V) for a in arrays):
            raise ValueError(f"per-variant arrays must have one common length, got {[len(a) for a in arrays]}")
        if any(np.any(~np.isfinite(a) | (a <= 0)) for a in arrays):
            raise ValueError("body_scale, mass_scale and strength_scale must be finite and positive")
        col = lambda a: np.broadcast_to(np.ones(1) if a is None else np.atleast_1d(np.asarray(a, float)), (V,))  # noqa
        s, ms, ss = col(body_scale), col(mass_scale), col(strength_scale)
        base = lambda a: a[:1]  # noqa: E731  (variants derive from variant 0)
        jtype, dof_jnt = np.asarray(self.jnt_type), np.asarray(self.dof_jnt)
        # translational: slide joints and a free joint's first three DOFs (its position)
        linear = (jtype[dof_jnt] == SLIDE) | ((jtype[dof_jnt] == FREE)
                                              & (np.arange(self.nv) - np.asarray(self.jnt_dofadr)[dof_jnt] < 3))
        passive = lambda rot, lin, is_lin: s[:, None] ** np.where(is_lin, lin, rot) * ms[:, None]  # noqa: E731
        return dataclasses.replace(
            self,
            body_pos=_frozen(base(self.body_pos) * s[:, None, None]),
            body_ipos=_frozen(base(self.body_ipos) * s[:, None, None]),
            body_mass=_frozen(base(self.body_mass) * (s**3 * ms)[:, None]),
            body_inertia=_frozen(base(self.body_inertia) * (s**5 * ms)[:, None, None]),
            jnt_pos=_frozen(base(self.jnt_pos) * s[:, None, None]),
            jnt_stiffness=_frozen(base(self.jnt_stiffness) * passive(4.0, 2.0, jtype == SLIDE)),
            dof_armature=_frozen(base(self.dof_armature) * passive(5.0, 3.0, linear)),
            dof_damping=_frozen(base(self.dof_damping) * passive(4.5, 2.5, linear)),
            strength_pos=_frozen(base(self.strength_pos) * (s**3 * ss)[:, None]),
            strength_neg=_frozen(base(self.strength_neg) * (s**3 * ss)[:, None]),
            support_pos=_frozen(base(self.support_pos) * s[:, None, None]),
            support_radius=_frozen(base(self.support_radius) * s[:, None]),
            body_scale=_frozen(base(self.body_scale) * s),
            _device_models={},
            _unscaled=self.unscaled(),
        )

    def device_model(self, device):
        """The model's arrays on a Warp device (uploaded once per device and kept)."""
        import warp as wp
        key = str(wp.get_device(device))
        with _UPLOAD:  # threads (walk.py's planning) share a character
            models = self._device_models
            if key not in models and isinstance(models, _Gathered):
                from .kernels.dynamics import gather_model
                idx = wp.array(models.variants.astype(np.int32), dtype=int, device=key)
                models[key] = gather_model(models.source.device_model(key), idx, key)
            if key not in models:
                from .kernels.dynamics import make_model
                models[key] = make_model(self, key)
        return models[key]


def load_character(path_or_name: str | pathlib.Path) -> Character:
    """Load a character from an MJCF file, or a built-in one by name (``"humanoid"``)."""
    key = str(path_or_name)
    path = BUILTIN.get(key, pathlib.Path(key))
    source = str(path)
    if not path.is_file():
        known = ", ".join(sorted(BUILTIN))
        raise CharacterError(source, f"no such file (built-in characters: {known})")
    text = path.read_text(errors="replace")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        _expand_ball_joints(spec, source, text)
        m = spec.compile()
    except CharacterError:
        raise
    except Exception as e:  # MuJoCo's parser and compiler errors name the element and line
        msg = " ".join(str(e).split())
        line = re.search(r"(?:Line number=|line )(\d+)", msg)
        raise CharacterError(source, f"MuJoCo could not compile the MJCF: {msg}",
                             int(line.group(1)) if line else None) from None
    _refuse_unsupported(m, source, text)
    return _from_mj_model(m, path.stem if key not in BUILTIN else key, source, text)


def _from_mj_model(m: mujoco.MjModel, name: str, source: str, text: str | None) -> Character:
    O = mujoco.mjtObj
    nm = lambda obj, i: mujoco.mj_id2name(m, obj, i) or f"{obj.name[6:].lower()}{i}"  # noqa: E731
    joint_names = [nm(O.mjOBJ_JOINT, j) for j in range(m.njnt)]
    dof_names = []
    for j in range(m.njnt):
        if m.jnt_type[j] == FREE:
            dof_names += [f"{joint_names[j]}_{a}" for a in ("x", "y", "z", "rx", "ry", "rz")]
        else:
            dof_names.append(joint_names[j])
    dof_range = np.full((m.nv, 2), [-np.inf, np.inf])
    for j in range(m.njnt):
        if m.jnt_type[j] != FREE and m.jnt_limited[j]:
            dof_range[m.jnt_dofadr[j]] = m.jnt_range[j]
    pos, neg = _strength(m, source, text)
    off = lambda bit: bool(m.opt.disableflags & int(bit))  # noqa: E731
    D = mujoco.mjtDisableBit
    gravity = np.zeros(3) if off(D.mjDSBL_GRAVITY) else m.opt.gravity
    stiffness = np.zeros(m.njnt) if off(D.mjDSBL_SPRING) else m.jnt_stiffness
    damping = np.zeros(m.nv) if off(D.mjDSBL_DAMPER) else m.dof_damping
    sp_names, sp_body, sp_pos, sp_radius = _support_points(m)
    V = lambda a: _frozen(np.asarray(a, float)[None])  # noqa: E731  one variant
    return Character(
        name=name, source=source, mj_model=m, nq=m.nq, nv=m.nv,
        body_names=[nm(O.mjOBJ_BODY, b) for b in range(1, m.nbody)],
        joint_names=joint_names, dof_names=dof_names,
        body_parent=_frozen(m.body_parentid, np.int32), body_root=_frozen(m.body_rootid, np.int32),
        body_jntadr=_frozen(m.body_jntadr, np.int32), body_jntnum=_frozen(m.body_jntnum, np.int32),
        body_quat=_frozen(m.body_quat), body_iquat=_frozen(m.body_iquat),
        body_pos=V(m.body_pos), body_ipos=V(m.body_ipos), body_mass=V(m.body_mass),
        body_inertia=V(m.body_inertia),
        jnt_type=_frozen(m.jnt_type, np.int32), jnt_qposadr=_frozen(m.jnt_qposadr, np.int32),
        jnt_dofadr=_frozen(m.jnt_dofadr, np.int32), jnt_pos=V(m.jnt_pos), jnt_axis=_frozen(m.jnt_axis),
        jnt_stiffness=V(stiffness),
        dof_body=_frozen(m.dof_bodyid, np.int32), dof_jnt=_frozen(m.dof_jntid, np.int32),
        dof_parent=_frozen(m.dof_parentid, np.int32), dof_armature=V(m.dof_armature),
        dof_damping=V(damping), dof_range=_frozen(dof_range),
        qpos0=_frozen(m.qpos0), qpos_spring=_frozen(m.qpos_spring), gravity=_frozen(gravity),
        strength_pos=V(pos), strength_neg=V(neg),
        support_point_names=sp_names, support_body=_frozen(sp_body, np.int32),
        support_pos=V(sp_pos), support_radius=V(sp_radius),
        support_groups=_support_groups(source),
    )


def _support_groups(source: str) -> dict:
    """Named support groups from ``<model>.groups.toml`` beside the MJCF, if there is one."""
    import tomllib
    path = pathlib.Path(source).with_name(pathlib.Path(source).stem + ".groups.toml")
    if not path.is_file():
        return {}
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise CharacterError(str(path), f"not valid TOML: {e}") from None
    for k, v in data.items():
        if not (isinstance(v, list) and v and all(isinstance(x, str) for x in v)):
            line = next((n + 1 for n, s in enumerate(text.splitlines()) if s.split("=")[0].strip() == k), None)
            raise CharacterError(str(path), f"group '{k}' must be a list of body names or point patterns", line)
    return data
