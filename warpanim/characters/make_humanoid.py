"""Generate ``humanoid.xml``, warpanim's built-in adult humanoid, from published tables.

Run ``python warpanim/characters/make_humanoid.py`` to rewrite the MJCF next to this file;
a test checks that the shipped file is exactly what this script writes.

Sources
-------
* Segment masses, centre-of-mass positions and radii of gyration: de Leva (1996),
  "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29(9),
  male table (reference subject 1.741 m, 73 kg). Scaled here to 1.75 m and 70 kg.
* Joint ranges: typical active ranges of motion of healthy adults (AAOS / Norkin & White),
  but for the ankle's dorsiflexion: 35 degrees, a loaded ankle's range. Measured under body
  weight (the tibia leaning over the foot, the weight-bearing lunge test) dorsiflexion is much
  larger than the 20 degrees of non-weight-bearing tables, and the two measures correlate only
  moderately (Rabin et al. 2015, J. Athl. Train. 50(1), 30-35). A joint limit stands for where
  the tissues stop the joint, and the walk's late stance at long strides loads the ankle there
  (at 25 degrees its stance foot rolled onto its toe edge and spun; docs/motions-log.md).
* Peak joint torques: maximum voluntary isometric torques of young adult men, e.g.
  Anderson, Madigan & Nussbaum (2007) for hip, knee and ankle, Harbo et al. (2012) and
  Kumar (2004) for the upper body and trunk. They become each DOF's muscle strength through
  motor actuators with ``gear=1`` and ``ctrlrange = [-negative peak, positive peak]`` (N m).

Frames and signs: the character faces +X, +Y is its left, +Z is up; it stands with its
soles on z = 0. Every DOF is named ``<joint>_<motion>[_l|_r]`` and its positive direction
is the same anatomical motion on both sides (flexion, abduction, internal rotation,
dorsiflexion, inversion, pronation), so left and right keys mirror without sign flips.
"""

from __future__ import annotations

import pathlib

STATURE, MASS = 1.75, 70.0
K = STATURE / 1.741  # de Leva's reference stature

# de Leva (1996) male: mass fraction, length (m, reference subject), CoM from the proximal
# end (fraction of length), radii of gyration about sagittal (x), transverse (y),
# longitudinal (z) axes (fraction of length).
DE_LEVA = {
    "head": (0.0694, 0.2033, 0.5976, 0.362, 0.376, 0.312),  # vertex - mid-gonion
    "upper_trunk": (0.1596, 0.1707, 0.2999, 0.716, 0.454, 0.659),  # suprasternale - xiphion
    "middle_trunk": (0.1633, 0.2155, 0.4502, 0.482, 0.383, 0.468),  # xiphion - omphalion
    "lower_trunk": (0.1117, 0.1457, 0.6115, 0.615, 0.551, 0.587),  # omphalion - mid-hip
    "upper_arm": (0.0271, 0.2817, 0.5772, 0.285, 0.269, 0.158),
    "forearm": (0.0162, 0.2689, 0.4574, 0.276, 0.265, 0.121),
    "hand": (0.0061, 0.0862, 0.7900, 0.628, 0.513, 0.401),
    "thigh": (0.1416, 0.4222, 0.4095, 0.329, 0.329, 0.149),
    "shank": (0.0433, 0.4340, 0.4395, 0.251, 0.246, 0.102),  # knee - ankle joint centre
    "foot": (0.0137, 0.2581, 0.4415, 0.257, 0.245, 0.124),  # heel - toe tip
}


def seg(name):
    """Mass (kg), length (m), CoM distance from the proximal end (m), principal inertia about x, y, z."""
    frac, length, com, rx, ry, rz = DE_LEVA[name]
    m, L = frac * MASS, length * K
    return m, L, com * L, tuple(m * (r * L) ** 2 for r in (rx, ry, rz))


def f(*v):
    return " ".join(f"{x:.6g}" for x in v)


# Lengths along the standing body (m).
ANKLE_H = 0.068 * K  # sole to ankle joint centre
SHANK, THIGH = seg("shank")[1], seg("thigh")[1]
HIP_Z = ANKLE_H + SHANK + THIGH
LPT, MPT, UPT = seg("lower_trunk")[1], seg("middle_trunk")[1], seg("upper_trunk")[1]
HIP_Y = 0.088 * K  # half the distance between the hip joint centres
SHOULDER_Y, SHOULDER_DZ = 0.180 * K, -0.025 * K  # shoulder joint centre, from suprasternale
HEAD_LEN = STATURE - (HIP_Z + LPT + MPT + UPT)  # suprasternale to vertex (head and neck)

# (name, axis, range in degrees, peak torque in the positive direction, in the negative direction)
# Axes are given for the left side; the right side mirrors the x and z axes.
SPINE = [("flex", "0 1 0", (-30, 70), 180, 250), ("bend", "1 0 0", (-35, 35), 150, 150),
         ("rot", "0 0 1", (-40, 40), 80, 80)]
NECK = [("flex", "0 1 0", (-60, 50), 40, 50), ("bend", "1 0 0", (-40, 40), 40, 40),
        ("rot", "0 0 1", (-70, 70), 25, 25)]
SHOULDER = [("flex", "0 -1 0", (-50, 170), 80, 100), ("abd", "1 0 0", (-30, 170), 80, 100),
            ("rot", "0 0 -1", (-90, 70), 60, 45)]
ELBOW = [("flex", "0 -1 0", (-5, 150), 75, 60), ("pron", "0 0 -1", (-80, 80), 10, 10)]
HIP = [("flex", "0 -1 0", (-30, 120), 180, 260), ("abd", "1 0 0", (-30, 45), 150, 170),
       ("rot", "0 0 -1", (-45, 45), 80, 80)]
KNEE = [("flex", "0 1 0", (-5, 150), 140, 260), ("rot", "0 0 -1", (-25, 25), 30, 30)]
ANKLE = [("flex", "0 -1 0", (-50, 35), 50, 200), ("inv", "-1 0 0", (-20, 30), 40, 30)]

ARMATURE, DAMPING = 0.01, 0.5  # kg m^2 and N m s / rad, every hinge


def mirror(axis, side):
    if side == "l":
        return axis
    x, y, z = (float(c) for c in axis.split())
    return f(-x + 0.0, y, -z + 0.0)


class Writer:
    def __init__(self):
        self.lines, self.motors = [], []

    def add(self, depth, text):
        self.lines.append("  " * depth + text)

    def inertial(self, depth, pos, mass, diag):
        self.add(depth, f'<inertial pos="{f(*pos)}" mass="{mass:.6g}" diaginertia="{f(*diag)}"/>')

    def joints(self, depth, joint, dofs, side=None):
        for motion, axis, (lo, hi), pos_peak, neg_peak in dofs:
            name = f"{joint}_{motion}" + (f"_{side}" if side else "")
            ax = mirror(axis, side) if side else axis
            self.add(depth, f'<joint name="{name}" axis="{ax}" range="{lo} {hi}"/>')
            self.motors.append((name, neg_peak, pos_peak))


def arm(w, side, depth):
    s = 1 if side == "l" else -1
    m_ua, l_ua, c_ua, i_ua = seg("upper_arm")
    m_fa, l_fa, c_fa, i_fa = seg("forearm")
    m_h, l_h, c_h, i_h = seg("hand")
    top = MPT + UPT  # suprasternale, above the lumbar joint
    w.add(depth, f'<body name="upper_arm_{side}" pos="{f(0, s * SHOULDER_Y, top + SHOULDER_DZ)}">')
    w.inertial(depth + 1, (0, 0, -c_ua), m_ua, i_ua)
    w.joints(depth + 1, "shoulder", SHOULDER, side)
    w.add(depth + 1, f'<geom name="upper_arm_{side}" type="capsule" fromto="{f(0, 0, -0.03, 0, 0, -l_ua + 0.03)}" size="0.045"/>')
    w.add(depth + 1, f'<body name="forearm_{side}" pos="{f(0, 0, -l_ua)}">')
    w.inertial(depth + 2, (0, 0, -c_fa), m_fa, i_fa)
    w.joints(depth + 2, "elbow", ELBOW, side)
    w.add(depth + 2, f'<geom name="forearm_{side}" type="capsule" fromto="{f(0, 0, -0.02, 0, 0, -l_fa + 0.02)}" size="0.038"/>')
    w.add(depth + 2, f'<body name="hand_{side}" pos="{f(0, 0, -l_fa)}">')
    w.inertial(depth + 3, (0, 0, -c_h), m_h, i_h)
    w.add(depth + 3, f'<geom name="hand_{side}" type="sphere" pos="{f(0, 0, -0.06 * K)}" size="0.045"/>')
    w.add(depth + 2, "</body>")
    w.add(depth + 1, "</body>")
    w.add(depth, "</body>")


def leg(w, side, depth):
    s = 1 if side == "l" else -1
    m_t, l_t, c_t, i_t = seg("thigh")
    m_s, l_s, c_s, i_s = seg("shank")
    m_f, l_f, c_f, (fsag, ftr, flong) = seg("foot")
    heel = -0.050 * K  # heel behind the ankle joint centre
    w.add(depth, f'<body name="thigh_{side}" pos="{f(0, s * HIP_Y, 0)}">')
    w.inertial(depth + 1, (0, 0, -c_t), m_t, i_t)
    w.joints(depth + 1, "hip", HIP, side)
    w.add(depth + 1, f'<geom name="thigh_{side}" type="capsule" fromto="{f(0, 0, -0.06, 0, 0, -l_t + 0.04)}" size="0.07"/>')
    w.add(depth + 1, f'<body name="shin_{side}" pos="{f(0, 0, -l_t)}">')
    w.inertial(depth + 2, (0, 0, -c_s), m_s, i_s)
    w.joints(depth + 2, "knee", KNEE, side)
    w.add(depth + 2, f'<geom name="shin_{side}" type="capsule" fromto="{f(0, 0, -0.04, 0, 0, -l_s + 0.06)}" size="0.05"/>')
    w.add(depth + 2, f'<body name="foot_{side}" pos="{f(0, 0, -l_s)}">')
    # the foot's long axis is x: longitudinal radius about x, transverse about y, sagittal about z
    w.inertial(depth + 3, (heel + c_f, 0, -ANKLE_H / 2), m_f, (flong, ftr, fsag))
    w.joints(depth + 3, "ankle", ANKLE, side)
    # two boxes: the heel and the forefoot; their bottom corners are the support points
    mid = heel + 0.52 * l_f
    hz, zc = 0.022 * K, -ANKLE_H + 0.022 * K
    w.add(depth + 3, f'<geom name="heel_{side}" type="box" pos="{f((heel + mid) / 2, 0, zc)}" size="{f((mid - heel) / 2, 0.034 * K, hz)}"/>')
    w.add(depth + 3, f'<geom name="toe_{side}" type="box" pos="{f((mid + heel + l_f) / 2, s * 0.004 * K, zc)}" size="{f((heel + l_f - mid) / 2, 0.046 * K, hz)}"/>')
    w.add(depth + 2, "</body>")
    w.add(depth + 1, "</body>")
    w.add(depth, "</body>")


def build() -> str:
    w = Writer()
    m_l, _, c_l, i_l = seg("lower_trunk")
    m_m, _, c_m, i_m = seg("middle_trunk")
    m_u, _, c_u, i_u = seg("upper_trunk")
    m_h, l_h, c_h, i_h = seg("head")
    # torso = middle + upper trunk, one rigid body above the lumbar joint (omphalion)
    z_m, z_u = MPT - c_m, MPT + UPT - c_u  # CoMs above the lumbar joint
    m_t = m_m + m_u
    z_t = (m_m * z_m + m_u * z_u) / m_t
    i_t = tuple(a + b + (m_m * (z_m - z_t) ** 2 + m_u * (z_u - z_t) ** 2) * (k < 2)
                for k, (a, b) in enumerate(zip(i_m, i_u)))
    head_com = HEAD_LEN - c_h  # de Leva's head CoM is measured from the vertex

    w.add(0, '<mujoco model="warpanim_humanoid">')
    w.add(1, "<!-- Written by warpanim/characters/make_humanoid.py; edit that script, not this file. -->")
    w.add(1, '<compiler angle="degree" autolimits="true"/>')
    w.add(1, '<option timestep="0.001"/>')
    w.add(1, "<default>")
    w.add(2, f'<joint type="hinge" armature="{ARMATURE}" damping="{DAMPING}" limited="true"/>')
    w.add(2, '<geom contype="1" conaffinity="1" friction="1 0.005 0.0001" rgba="0.75 0.6 0.5 1"/>')
    w.add(2, '<motor gear="1" ctrllimited="true"/>')
    w.add(1, "</default>")
    w.add(1, "<worldbody>")
    w.add(2, '<geom name="floor" type="plane" size="0 0 0.05" rgba="0.4 0.45 0.5 1"/>')
    w.add(2, f'<body name="pelvis" pos="{f(0, 0, HIP_Z)}">')
    w.add(3, '<freejoint name="root"/>')
    w.inertial(3, (0, 0, LPT - c_l), m_l, i_l)
    w.add(3, f'<geom name="pelvis" type="capsule" fromto="{f(0, -0.07, 0.06, 0, 0.07, 0.06)}" size="0.09"/>')
    w.add(3, f'<body name="torso" pos="{f(0, 0, LPT)}">')
    w.inertial(4, (0, 0, z_t), m_t, i_t)
    w.joints(4, "spine", SPINE)
    # the trunk is flat at the back and front (a box, not a round capsule): lying, it rests on
    # its corners instead of rolling about its long axis like a log
    z0, z1 = 0.02, MPT + UPT - 0.10
    w.add(4, f'<geom name="trunk" type="box" pos="{f(0, 0, (z0 + z1) / 2)}" size="{f(0.10 * K, 0.14 * K, (z1 - z0) / 2)}"/>')
    w.add(4, f'<geom name="chest" type="capsule" fromto="{f(0, -0.12, MPT + UPT - 0.08, 0, 0.12, MPT + UPT - 0.08)}" size="0.08"/>')
    w.add(4, f'<body name="head" pos="{f(0, 0, MPT + UPT)}">')
    w.inertial(5, (0, 0, head_com), m_h, i_h)
    w.joints(5, "neck", NECK)
    w.add(5, f'<geom name="head" type="sphere" pos="{f(0.01, 0, HEAD_LEN - 0.11)}" size="0.1"/>')
    w.add(4, "</body>")
    arm(w, "l", 4)
    arm(w, "r", 4)
    w.add(3, "</body>")
    leg(w, "l", 3)
    leg(w, "r", 3)
    w.add(2, "</body>")
    w.add(1, "</worldbody>")
    w.add(1, "<actuator>")
    for name, neg, pos in w.motors:
        w.add(2, f'<motor name="{name}" joint="{name}" ctrlrange="{-neg} {pos}"/>')
    w.add(1, "</actuator>")
    w.add(0, "</mujoco>")
    return "\n".join(w.lines) + "\n"


PATH = pathlib.Path(__file__).with_name("humanoid.xml")

if __name__ == "__main__":
    PATH.write_text(build())
    print(f"wrote {PATH}")
