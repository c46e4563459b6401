"""USD export with UsdSkel: ``wa.export_usd(result | [results], "out/crowd.usda", contact=None)``.

The stage (upAxis Z, metersPerUnit 1, timeCodesPerSecond = framesPerSecond = the result's fps,
one time code per output frame):

    /Prototypes/<model>            class: a SkelRoot per character model, instanced by every instance
        Skel                       Skeleton: one joint per body, parents first ("pelvis/torso/head"),
                                   bind = world and rest = local transforms of the MJCF's rest pose
        Geom/<geom>                Mesh per MJCF geom (capsule, box, sphere, ...), rigidly bound to its body
    /World                         default prim
        Ground, Box_<k>            the environment
        <model>/c_0000             SkelRoot referencing the prototype, instanceable, with its own
                                   skel:animationSource and displayColor (by status)
        <model>/Animations/a_0000  SkelAnimation: per joint translations, rotations, scales, time-sampled

A variant's body scale is the root joint's scale (the prototype's meshes grow with it); the
translations below it are divided by it, so joint positions are warpanim's forward kinematics.
usd-core (``pxr``) is imported only here. The file is written atomically.
"""

from __future__ import annotations

import numpy as np

from .atomic import atomic_path
from .dynamics import forward_kinematics
from .result import Result
from .rotations import qconj, qmul, qrot

STATUS_COLOR = {0: (0.75, 0.75, 0.75), 1: (0.35, 0.6, 0.85), 2: (0.9, 0.2, 0.15), 3: (0.9, 0.2, 0.15)}


def export_usd(results, path, contact=None):
    """Write one or several Results (character models side by side, same fps and frames), or
    what ``wa.run`` returned."""
    from pxr import Sdf, Usd, UsdGeom

    results = getattr(results, "results", results)  # a SceneRun (wa.run) holds one Result per group
    results = [results] if isinstance(results, Result) else list(results)
    if not results:
        raise ValueError("nothing to export")
    fps, nframes = results[0].fps, len(results[0].times)
    for r in results:
        if r.fps != fps or len(r.times) != nframes:
            raise ValueError("all results of one stage need the same fps and number of frames")
    if nframes == 0:
        raise ValueError("the result has no frames (was the simulation created with fps=...?)")
    with atomic_path(path) as tmp:
        stage = Usd.Stage.CreateNew(str(tmp))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        stage.SetTimeCodesPerSecond(fps)
        stage.SetFramesPerSecond(fps)
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(nframes - 1)
        world = UsdGeom.Xform.Define(stage, "/World")
        stage.SetDefaultPrim(world.GetPrim())
        stage.CreateClassPrim("/Prototypes")
        names = set()
        for r in results:
            name = _identifier(r.name or r.character.name)
            while name in names:
                name += "_"
            names.add(name)
            proto = _prototype(stage, r.character, Sdf.Path(f"/Prototypes/{name}"))
            _instances(stage, r, proto, Sdf.Path(f"/World/{name}"))
        _environment(stage, results, contact)
        stage.GetRootLayer().Save()


def _identifier(s: str) -> str:
    out = "".join(c if c.isalnum() or c == "_" else "_" for c in s)
    return out if out and not out[0].isdigit() else f"_{out}"


def joint_paths(ch) -> list[str]:
    """UsdSkel joint paths of the character's bodies, parents first (MuJoCo's body order)."""
    paths = []
    for b in range(1, ch.nbody + 1):
        p = ch.body_parent[b]
        name = _identifier(ch.body_names[b - 1])
        paths.append(name if p == 0 else f"{paths[p - 1]}/{name}")
    return paths


def local_transforms(ch, x: np.ndarray):
    """Parent-relative translations [..., nbody, 3] and rotations [..., nbody, 4] (wxyz) from
    world poses x [..., nbody, 7] (forward_kinematics); the root's are world."""
    par = ch.body_parent[1:] - 1  # -1 for roots
    pos, quat = x[..., :3], x[..., 3:]
    ppos = np.where((par >= 0)[:, None], pos[..., np.maximum(par, 0), :], 0.0)
    pquat = np.where((par >= 0)[:, None], quat[..., np.maximum(par, 0), :], np.array([1.0, 0, 0, 0]))
    inv = qconj(pquat)
    return qrot(inv, pos - ppos), qmul(inv, quat)


def _matrix(pos, quat):
    from pxr import Gf
    m = Gf.Matrix4d(1.0)
    m.SetRotateOnly(Gf.Quatd(float(quat[0]), Gf.Vec3d(*map(float, quat[1:]))))
    m.SetTranslateOnly(Gf.Vec3d(*map(float, pos)))
    return m


# ---------------------------------------------------------------------------------- prototype


def _prototype(stage, ch, path):
    import mujoco
    from pxr import UsdGeom, UsdSkel, Vt

    root = UsdSkel.Root.Define(stage, path)
    skel = UsdSkel.Skeleton.Define(stage, path.AppendChild("Skel"))
    joints = joint_paths(ch)
    m = ch.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    x = np.concatenate([d.xpos[1:], d.xquat[1:]], 1)
    t, r = local_transforms(ch, x)
    skel.CreateJointsAttr(Vt.TokenArray(joints))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([_matrix(p, q) for p, q in zip(d.xpos[1:], d.xquat[1:])]))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([_matrix(p, q) for p, q in zip(t, r)]))
    UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().SetTargets([skel.GetPath()])
    geom_scope = UsdGeom.Scope.Define(stage, path.AppendChild("Geom"))
    for g in range(m.ngeom):
        b = m.geom_bodyid[g]
        if b == 0:
            continue
        mesh = _geom_mesh(m, g)
        if mesh is None:
            continue
        pts, faces = mesh
        R = d.geom_xmat[g].reshape(3, 3)
        world_pts = pts @ R.T + d.geom_xpos[g]
        name = _identifier(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}")
        gm = UsdGeom.Mesh.Define(stage, geom_scope.GetPath().AppendChild(name))
        gm.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(world_pts.astype(np.float32)))
        gm.CreateFaceVertexCountsAttr(Vt.IntArray([len(f) for f in faces]))
        gm.CreateFaceVertexIndicesAttr(Vt.IntArray([int(i) for f in faces for i in f]))
        gm.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        gm.CreateExtentAttr(Vt.Vec3fArray([tuple(map(float, world_pts.min(0))), tuple(map(float, world_pts.max(0)))]))
        bind = UsdSkel.BindingAPI.Apply(gm.GetPrim())
        bind.CreateJointIndicesPrimvar(True, 1).Set(Vt.IntArray([int(b - 1)]))
        bind.CreateJointWeightsPrimvar(True, 1).Set(Vt.FloatArray([1.0]))
        bind.CreateSkeletonRel().SetTargets([skel.GetPath()])
    return root


def _geom_mesh(m, g, seg: int = 12):
    """Points [P, 3] (geom frame) and faces of geom g, or None for types without a shape here."""
    import mujoco
    t, size = int(m.geom_type[g]), m.geom_size[g]
    G = mujoco.mjtGeom
    if t == int(G.mjGEOM_BOX):
        c = np.array([[(1 if k & 1 else -1), (1 if k & 2 else -1), (1 if k & 4 else -1)] for k in range(8)]) * size
        faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
        return c, faces
    if t in (int(G.mjGEOM_SPHERE), int(G.mjGEOM_CAPSULE), int(G.mjGEOM_ELLIPSOID), int(G.mjGEOM_CYLINDER)):
        r = size[0]
        half = size[1] if t in (int(G.mjGEOM_CAPSULE), int(G.mjGEOM_CYLINDER)) else 0.0
        if t == int(G.mjGEOM_CYLINDER):
            rings = [(-half, r), (half, r)]
        else:  # a hemisphere at each end of the axis (a sphere: half = 0, one equator)
            a = np.linspace(-np.pi / 2, np.pi / 2, seg // 2 + 1)
            lower = [(-half + r * np.sin(x), r * np.cos(x)) for x in a[a <= 0]]
            upper = [(half + r * np.sin(x), r * np.cos(x)) for x in a[a >= 0]]
            rings = lower + (upper[1:] if half == 0 else upper)
        ang = 2 * np.pi * np.arange(seg) / seg
        pts = np.array([[rr * np.cos(a), rr * np.sin(a), z] for z, rr in rings for a in ang])
        if t == int(G.mjGEOM_ELLIPSOID):
            pts = pts / r * size[:3]
        faces = [(k * seg + j, k * seg + (j + 1) % seg, (k + 1) * seg + (j + 1) % seg, (k + 1) * seg + j)
                 for k in range(len(rings) - 1) for j in range(seg)]
        if t == int(G.mjGEOM_CYLINDER):
            faces += [tuple(range(seg - 1, -1, -1)), tuple(range(seg, 2 * seg))]
        return pts, faces
    return None


# ---------------------------------------------------------------------------------- instances


def _instances(stage, r: Result, proto, path):
    from pxr import Gf, Sdf, UsdGeom, UsdSkel, Vt

    ch = r.character
    F, N = r.q.shape[:2]
    x = np.stack([forward_kinematics(ch, r.q[f]) for f in range(F)], 1)  # [N, F, nbody, 7]
    t, rot = local_transforms(ch, x.astype(float))
    s = r.scales().astype(np.float16)  # UsdSkel scales are half3: divide by what the file holds
    roots = ch.body_parent[1:] == 0
    t[:, :, ~roots] /= s.astype(float)[:, None, None, None]
    joints = Vt.TokenArray(joint_paths(ch))
    UsdGeom.Scope.Define(stage, path)
    anims = UsdGeom.Scope.Define(stage, path.AppendChild("Animations")).GetPath()
    for i in range(N):
        anim = UsdSkel.Animation.Define(stage, anims.AppendChild(f"a_{i:04d}"))
        anim.CreateJointsAttr(joints)
        ta, ra, sa = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
        scale = np.ones((ch.nbody, 3), np.float16)
        scale[roots] = s[i]
        sa.Set(Vt.Vec3hArray.FromNumpy(scale))
        for f in range(F):
            ta.Set(Vt.Vec3fArray.FromNumpy(t[i, f].astype(np.float32)), f)
            ra.Set(Vt.QuatfArray([Gf.Quatf(*map(float, q)) for q in rot[i, f]]), f)
        inst = stage.DefinePrim(path.AppendChild(f"c_{i:04d}"))
        inst.GetReferences().AddInternalReference(proto.GetPath())
        inst.SetInstanceable(True)
        UsdSkel.BindingAPI.Apply(inst).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
        UsdGeom.PrimvarsAPI(inst).CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray,
                                                UsdGeom.Tokens.constant).Set(
            Vt.Vec3fArray([STATUS_COLOR.get(int(r.status[i]), STATUS_COLOR[0])]))


def _environment(stage, results, contact):
    from pxr import Gf, UsdGeom, Vt
    lo = np.min([r.q[:, :, :2].min((0, 1)) for r in results if r.character.free_root] or [np.zeros(2)], 0) - 2
    hi = np.max([r.q[:, :, :2].max((0, 1)) for r in results if r.character.free_root] or [np.zeros(2)], 0) + 2
    z = 0.0 if contact is None else float(contact.ground_z)
    if contact is None or contact.ground:
        g = UsdGeom.Mesh.Define(stage, "/World/Ground")
        pts = [(lo[0], lo[1], z), (hi[0], lo[1], z), (hi[0], hi[1], z), (lo[0], hi[1], z)]
        g.CreatePointsAttr(Vt.Vec3fArray([tuple(map(float, p)) for p in pts]))
        g.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
        g.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
        g.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        g.CreateExtentAttr(Vt.Vec3fArray([tuple(map(float, pts[0])), tuple(map(float, pts[2]))]))
    for k, box in enumerate(contact.boxes if contact is not None else []):
        c = UsdGeom.Cube.Define(stage, f"/World/Box_{k}")
        c.CreateSizeAttr(2.0)
        q = np.asarray(box[2] if len(box) > 2 and box[2] is not None else (1, 0, 0, 0), float)
        q = q / np.linalg.norm(q)
        c.AddTranslateOp().Set(Gf.Vec3d(*map(float, box[0])))
        c.AddOrientOp().Set(Gf.Quatf(*map(float, q)))
        c.AddScaleOp().Set(Gf.Vec3f(*map(float, box[1])))
