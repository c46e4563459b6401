"""``jump``: a vertical jump in place with balance, a feedback movement (keys at every tick).

Crouch, hold, push off, fly, land, stand up. At every tick the legs are posed as in ``stand``
(stand.py): the pelvis upright and placed so that the whole body's centre of mass goes over the
feet (stand's law, kp and kd, about a point 1.5 cm ahead of the sole's middle, BALANCE_AT; its
damping on the root's velocity, and from the touch-down on the CoM's, which the trunk's lean and
straightening in the landing do not move about), the legs solved in closed form from where the feet
are, the feet level; only the hips' height above the ankles follows the jump: the leg shortened
as a knee bent by ``depth`` at the bottom of the crouch, stretched to standing at take-off (the
extension fastest at take-off: a quarter cosine over ``push`` s), slightly bent in the air, then
bent by ``land`` and straightened again from the moment the feet touch. From 0.1 s before the
planned take-off, and whenever both feet are off the ground, the feet are sent where the body
can stop over them: their middle below the capture point (the CoM plus the root's horizontal
velocity times sqrt(h / g)), hip width apart. The trunk leans forward by half the knees' bend (so
that the pelvis goes back and the ankles need less dorsiflexion; chosen when their limit was 0.44
rad, now 0.61). The landing is found from the contacts: a foot that touches after both have left
the ground (or, if the body never leaves it, 0.1 s after the planned take-off). The arms are not
keyed: swinging them as the keyed jump did pitched the body back (docs/motions.md has what was
measured).

Why not keys: the keyed jump this replaces (same parameters) did not leave the ground. At 1 rad
of crouch an upright pelvis over the feet needs about 0.5 rad of ankle dorsiflexion, more than
the ankle then had, so the feet tipped onto their heels; and a push of 0.15 s asked the knees
for about their vmax at take-off, where Hill's curve leaves them no force. docs/motions.md has
the numbers.
"""

from __future__ import annotations

import numpy as np

from warpanim.conditions import All, Elapsed, Support
from warpanim.dynamics import centre_of_mass_velocity, forward_kinematics
from warpanim.movement import ElementaryMovement
from warpanim.params import Param
from warpanim.rotations import heading

from .legs import REACH, SIDE_SIGN, centre_of_mass, segments
from .stand import LEGS, MID_FOOT, balanced_pelvis, legs

LEADS = 0.02 * np.arange(1, 6)  # s: each tick keys the jump this far ahead
LEAN = 0.5  # rad of trunk lean (spine_flex) per rad of the knees' bend
AIR = 0.3  # rad: the knee's bend in flight
ABSORB, RECOVER = 0.15, 0.75  # s from touch-down to the landing's deepest point, and back to standing
BALANCE_AT = np.array([0.065, 0.0, 0.0])  # m in the foot's frame: the CoM is kept over this point,
# 1.5 cm ahead of stand's middle of the sole (MID_FOOT): over the middle, most falls tipped back after landing


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3 - 2 * u)


class Jump(ElementaryMovement):
    name = "jump"
    doc = ("Crouch to `depth`, hold, push off in `push` s, fly, land into `land` and stand up, balanced over the "
           "feet as `stand` is.")
    dofs = LEGS + ("spine_flex", "spine_bend")  # stand's
    params = (Param("depth", "float", (0.3, 1.6), 0.8, "rad", "knee flexion at the bottom of the crouch"),
              Param("crouch", "float", (0.2, 1.5), 0.45, "s", "time to crouch"),
              Param("hold", "float", (0.0, 1.0), 0.1, "s", "time at the bottom"),
              Param("push", "float", (0.08, 0.6), 0.25, "s", "push-off time: from the crouch to full extension "
                    "(shorter asks for more muscle speed)"),
              Param("land", "float", (0.2, 1.3), 0.7, "rad", "knee flexion that absorbs the landing"),
              Param("kp", "float", (0.0, 10.0), 0.5, "", "balance: CoM sent to -kp times its offset from the feet"),
              Param("kd", "float", (0.0, 2.0), 0.1, "s", "and to -kd times its velocity"))
    initial = Support("feet")
    intermediate = Support("body", present=False)
    final = All(Support("feet"), Elapsed(at_least=1.0, relative=True))
    feedback = True

    def duration(self, params):
        return np.asarray(params["crouch"]) + np.asarray(params["hold"]) + np.asarray(params["push"]) + 1.2

    def keys(self, t, state, params):
        ch, n = state.character, len(state.q)
        q, qd = state.q.astype(float), state.qd.astype(float)
        var = np.arange(n) % ch.num_variants
        p = {k: np.asarray(params[k], float) for k in ("depth", "crouch", "hold", "push", "land")}
        start = p["crouch"] + p["hold"]  # s: the push's beginning
        off = start + p["push"]  # s: take-off as planned
        feet = state.touching("feet")
        if np.all(t == 0):
            state.keep("left", np.zeros(n, bool))  # both feet have left the ground
            state.keep("down", np.full(n, np.inf))  # s: touch-down
        left, down = state.kept("left"), state.kept("down")
        left = left | ((t > start) & ~feet)
        down = np.where(np.isinf(down) & ((left & feet) | (~left & (t >= off + 0.1))), t, down)
        state.keep("left", left)
        state.keep("down", down)
        u = t[:, None] + LEADS  # [n, K]: the keys' times since the start
        d, la = p["depth"][:, None], p["land"][:, None]
        push = np.clip((u - start[:, None]) / p["push"][:, None], 0.0, 1.0)
        bend = d * smooth(u / p["crouch"][:, None])  # crouch, then hold
        bend = np.where(u >= start[:, None], d * np.cos(0.5 * np.pi * push), bend)  # push: fastest at take-off
        since = u - down[:, None]
        air = (u >= off[:, None]) & (since < 0)
        bend = np.where(air, AIR * smooth((u - off[:, None]) / 0.1), bend)
        landing = np.where(since < ABSORB, AIR + (la - AIR) * smooth(since / ABSORB),
                           la * (1 - smooth((since - ABSORB) / RECOVER)))
        bend = np.where(since >= 0, landing, bend)
        l1, l2, hip_y = segments(ch, var)
        L1, L2 = l1[:, None], l2[:, None]
        height = np.minimum(np.sqrt(L1 ** 2 + L2 ** 2 + 2 * L1 * L2 * np.cos(bend)), REACH * (L1 + L2))
        x = forward_kinematics(ch, q, device=state.device).astype(float)
        # the balance damps the root's velocity, from the touch-down the CoM's: the trunk's lean and
        # straightening in the landing move the root about the CoM (docs/motions.md, `jump`)
        landed = t >= down
        v = qd[:, :2]
        if landed.any():
            v = np.where(landed[:, None], centre_of_mass_velocity(ch, q, qd, device=state.device)[:, :2], v)
        pelvis = balanced_pelvis(ch, x, v, var, params["kp"], params["kd"], BALANCE_AT)
        com = centre_of_mass(ch, x, var)  # the feet in the air: their middle below the capture point
        h = np.maximum(com[:, 2] - x[:, ch.body_names.index("foot_l"), 2], 0.1)
        capture = com[:, :2] + qd[:, :2] * np.sqrt(h / 9.81)[:, None]
        yaw = heading(q[:, 3:7])
        fwd, side = np.stack([np.cos(yaw), np.sin(yaw)], 1), np.stack([-np.sin(yaw), np.cos(yaw)], 1)
        mid = capture - (MID_FOOT[0] * ch.body_scale[var])[:, None] * fwd  # the ankles' middle
        ankles = np.stack([mid + (SIDE_SIGN[s] * hip_y)[:, None] * side for s in "lr"], 1)
        out = legs(ch, x, q, var, pelvis, height, ankles, ~feet | np.any(air, 1))
        out["spine_flex"], out["spine_bend"] = LEAN * bend, np.zeros_like(bend)
        T = np.broadcast_to(LEADS, bend.shape)
        return {dof: (T, v) for dof, v in out.items()}

