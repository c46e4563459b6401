"""Contact of support points with the ground plane and static boxes (penalty method).

Each support point is a sphere (radius 0 for a vertex) on a body. Against the deepest
surface it penetrates (the plane z = ground_z, or any box) it gets
* a normal force max(0, k d - c v_n) (N): d the penetration (m), v_n the normal velocity;
* a tangential force from a stiction spring between the contact point and an anchor set where
  the contact began, -k_t x_t - c_t v_t, limited to mu times the normal force (Coulomb); while
  sliding, the anchor follows so that the spring carries exactly the Coulomb limit. This is
  Coulomb friction regularised by a spring: no creep while sticking, no chatter at zero speed.
The forces become per-body external forces xfrc [N, nbody, 6] (force, torque about the CoM,
world frame) for the dynamics; ``support`` [N, nsp] records which points touch, and ``cdamp``
[N, nsp, 7] each point's normal damping where it acts (kernels/dynamics.py, contact_damping: with
``implicit``, the step makes it implicit).
"""

import warp as wp

from .dynamics import Data, Model

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.struct
class Contact:
    """Contact parameters of a scene: stiffness N/m, damping N s/m, friction coefficient, surfaces."""

    stiffness: float
    damping: float
    tangent_stiffness: float
    tangent_damping: float
    friction: float
    implicit: int  # 1: the step makes the normal damping implicit (dynamics.contact_damping)
    ground: int  # 1: the plane z = ground_z exists
    ground_z: float
    nbox: int
    box_pos: wp.array(dtype=wp.vec3)  # centre, world, m
    box_rot: wp.array(dtype=wp.quat)  # orientation (Warp xyzw)
    box_half: wp.array(dtype=wp.vec3)  # half sizes, m


@wp.func
def nearest_surface(c: Contact, x: wp.vec3):
    """(normal, signed distance) of point x to the deepest surface: vec4(nx, ny, nz, distance)."""
    best = wp.vec4(0.0, 0.0, 1.0, 1.0e10)
    if c.ground:
        best = wp.vec4(0.0, 0.0, 1.0, x[2] - c.ground_z)
    for j in range(c.nbox):
        rot = c.box_rot[j]
        h = c.box_half[j]
        local = wp.quat_rotate_inv(rot, x - c.box_pos[j])
        closest = wp.vec3(wp.clamp(local[0], -h[0], h[0]), wp.clamp(local[1], -h[1], h[1]),
                          wp.clamp(local[2], -h[2], h[2]))
        diff = local - closest
        dist = wp.length(diff)
        n = wp.vec3(0.0, 0.0, 1.0)
        if dist > 0.0:
            n = diff / dist
        else:  # inside: leave through the nearest face
            dist = 1.0e10
            for a in range(3):
                depth = h[a] - wp.abs(local[a])
                if depth < dist:
                    dist = depth
                    n = wp.vec3(0.0)
                    n[a] = wp.sign(local[a])
            dist = -dist
        if dist < best[3]:
            nw = wp.quat_rotate(rot, n)
            best = wp.vec4(nw[0], nw[1], nw[2], dist)
    return best


@wp.func
def contact_forces(m: Model, c: Contact, d: Data, i: int, support: wp.array2d(dtype=int),
                   anchor: wp.array2d(dtype=wp.vec3), xfrc: wp.array3d(dtype=float),
                   fsp: wp.array3d(dtype=float), cdamp: wp.array3d(dtype=float)):
    """Add the contact forces of instance i to xfrc [N, nbody, 6]; each support point's own to
    fsp [N, nsp, 6] (force N, torque about its body's CoM N m, world; 0 where it does not touch);
    update support and anchor; and, where c.implicit, each point's normal damping to cdamp
    [N, nsp, 7]: the contact point (world, m), the surface normal and the damping (N s/m; 0
    where the normal force is clamped at 0), all 0 where it does not touch.
    Needs kinematics and com_velocity."""
    v = i % m.nvariant
    # the scene's contact is for body scale 1; a variant of scale L gets stiffness x L^2 and
    # damping x L^2.5, so that its contact is the unscaled one's on its own length and time scales
    ks = m.body_scale[v] * m.body_scale[v]
    cs = ks * wp.sqrt(m.body_scale[v])
    for s in range(m.nsp):
        b = m.sp_body[s]
        center = d.xpos[b, i] + wp.quat_rotate(d.xquat[b, i], m.sp_pos[v, s])
        r = m.sp_radius[v, s]
        hit = nearest_surface(c, center)
        depth = r - hit[3]
        touching = int(0)
        for k in range(6):
            fsp[i, s, k] = 0.0
        if c.implicit:
            for k in range(7):
                cdamp[i, s, k] = 0.0
        if depth > 0.0:
            n = wp.vec3(hit[0], hit[1], hit[2])
            p = center - r * n
            cv = d.cvel[b, i]
            vel = wp.spatial_bottom(cv) + wp.cross(wp.spatial_top(cv), p - d.xorigin[m.body_root[b], i])
            vn = wp.dot(vel, n)
            fn = ks * c.stiffness * depth - cs * c.damping * vn
            if c.implicit and fn > 0.0:
                cdamp[i, s, 6] = cs * c.damping
            fn = wp.max(fn, 0.0)
            if support[i, s] == 0:
                anchor[i, s] = p
            x = p - anchor[i, s]
            x = x - n * wp.dot(x, n)
            ft = -ks * c.tangent_stiffness * x - cs * c.tangent_damping * (vel - n * vn)
            limit = c.friction * fn
            f = wp.length(ft)
            if f > limit:
                ft = ft * (limit / f)
                anchor[i, s] = p + ft / (ks * c.tangent_stiffness)
            if c.implicit:
                for k in range(3):
                    cdamp[i, s, k] = p[k]
                    cdamp[i, s, 3 + k] = n[k]
            F = n * fn + ft
            T = wp.cross(p - d.xipos[b, i], F)
            for k in range(3):
                xfrc[i, b - 1, k] = xfrc[i, b - 1, k] + F[k]
                xfrc[i, b - 1, 3 + k] = xfrc[i, b - 1, 3 + k] + T[k]
                fsp[i, s, k] = F[k]
                fsp[i, s, 3 + k] = T[k]
            touching = 1
        support[i, s] = touching
