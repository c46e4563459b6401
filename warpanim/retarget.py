"""Recorded motion onto a character: ``wa.retarget(clip, ch, joint_map)`` (clip from
``wa.read_bvh``).

A joint map names, for BVH joints, the character's body whose origin sits at that joint
(``<model>.retarget.toml`` beside the MJCF ships maps, e.g. ``cmu`` for the CMU mocap BVH
conversions; ``load_map(ch, "cmu")``; the name ``warpanim`` maps warpanim's own BVH export,
whose joints are the bodies). The clip is brought into the character's world:

* Y-up to Z-up; the skeleton turned about the vertical so that its left (from the right hip
  to the left hip, or shoulder to shoulder, in its rest pose) is the character's left;
* scaled by the ratio of leg lengths (hip to knee to ankle) of the character and the skeleton
  in their rest poses, which also converts the file's units (cm, inches) to metres;
  (these two read the bodies by the built-in humanoid's names, thigh_l, shin_l, foot_l,
  upper_arm_l and their right twins; a character without them keeps the clip's heading and
  scale)
* the root body takes the root joint's orientation relative to the skeleton's rest pose.

Then every frame is one instance of a batched inverse kinematics (``wa.ik``, on the device):
the mapped bodies' origins to the joints' positions, the feet's and the head's far ends to
the joints below them (toe, head end), the root to its position and orientation, joint
ranges respected. A body whose bone points the same way in both rest poses (within 15 deg;
e.g. legs and spine, but not the arms of a T-pose clip on the arms-down humanoid) also takes
its joint's rotation from its rest pose. What these do not fix (the twist of a T-pose clip's
forearm) is chosen by the IK's pull toward mid-range. ``Retargeted.error`` says how far each
frame is from its position targets.
"""

from __future__ import annotations

import dataclasses
import pathlib
import tomllib

import numpy as np

from .bvh import Z_UP_TO_Y_UP, BVHError, Clip, end_site
from .character import Character

IDENTITY = "warpanim"


@dataclasses.dataclass
class Retargeted:
    times: np.ndarray  # [F] s
    q: np.ndarray  # [F, nq]
    error: np.ndarray  # [F] largest position error of any target, m
    scale: float  # character length / clip length (includes the file's unit)


def load_map(ch: Character, skeleton: str) -> dict[str, str]:
    """{BVH joint: body} for a named skeleton, from ``<model>.retarget.toml`` (or the identity
    for "warpanim")."""
    if skeleton == IDENTITY:
        return {b: b for b in ch.body_names}
    path = pathlib.Path(ch.source).with_name(pathlib.Path(ch.source).stem + ".retarget.toml")
    maps = tomllib.loads(path.read_text()) if path.is_file() else {}
    if skeleton not in maps:
        raise ValueError(f"no joint map '{skeleton}' for '{ch.name}' (maps: {', '.join([IDENTITY, *maps])}; "
                         f"add one as [{skeleton}] in {path})")
    out = maps[skeleton]
    bad = [b for b in out.values() if b not in ch.body_names]
    if bad:
        raise ValueError(f"{path}: [{skeleton}] maps to '{bad[0]}', which is not a body of '{ch.name}'")
    return dict(out)


def _to_z_up(P, W):
    C = Z_UP_TO_Y_UP
    return P @ C, np.einsum("ba,...bc,cd->...ad", C, W, C)


def retarget(clip: Clip, ch: Character, joint_map: dict, device=None, iterations: int = 200) -> Retargeted:
    """The clip's motion as q [F, nq] of the character (see the module docstring)."""
    from . import ik
    from .dynamics import forward_kinematics
    from .rotations import about_z, matrix, quat_from_matrix
    idx = {name.split(":")[-1]: j for j, name in enumerate(clip.names)}  # "mixamorig:Hips" is Hips
    missing = [j for j in joint_map if j not in idx]
    if missing:
        raise BVHError(f"the joint map names '{missing[0]}', which the clip does not have (joints: "
                       f"{', '.join(clip.names)})")
    body_of = {idx[j]: b for j, b in joint_map.items()}
    joint_of = {b: j for j, b in body_of.items()}
    root_body = ch.body_names[0]
    if root_body not in joint_of:
        raise BVHError(f"the joint map must map a joint to the root body '{root_body}'")
    P, W = _to_z_up(*clip.world())
    rest = dataclasses.replace(clip, frames=np.zeros((1, clip.frames.shape[1])))
    P0, W0 = _to_z_up(*rest.world())
    P0, W0 = P0[0], W0[0]
    x0 = forward_kinematics(ch, ch.rest_pose()[:1]).astype(float)[0]  # [nbody, 7]
    ours = {b: x0[k, :3] for k, b in enumerate(ch.body_names)}

    yaw = np.eye(3)
    for left, right in (("thigh_l", "thigh_r"), ("upper_arm_l", "upper_arm_r")):
        if left in joint_of and right in joint_of:
            theirs, mine = P0[joint_of[left]] - P0[joint_of[right]], ours[left] - ours[right]
            yaw = matrix(about_z(np.arctan2(mine[1], mine[0]) - np.arctan2(theirs[1], theirs[0])))
            break
    scale = 1.0
    for side in ("l", "r"):
        chain = [f"thigh_{side}", f"shin_{side}", f"foot_{side}"]
        if all(b in joint_of for b in chain):
            theirs = sum(np.linalg.norm(P0[joint_of[b]] - P0[joint_of[a]]) for a, b in zip(chain, chain[1:]))
            mine = sum(np.linalg.norm(ours[b] - ours[a]) for a, b in zip(chain, chain[1:]))
            scale = mine / theirs
            break
    world = lambda p: (p * scale) @ yaw.T  # noqa: E731
    F = len(clip.frames)
    children = {j: [c for c in range(len(clip.names)) if clip.parent[c] == j] for j in range(len(clip.names))}

    def rotation(j, b):
        """Body b's world orientation from joint j's, relative to both rest poses [F, 4]."""
        return quat_from_matrix(yaw @ W[:, j] @ W0[j].T @ yaw.T @ matrix(x0[ch.body_names.index(b), 3:]))

    def far_end(j):
        """Where joint j's bone ends: its one child joint, else its End Site; ([F, 3], rest [3]) or None."""
        kids = children[j]
        if len(kids) == 1:
            return P[:, kids[0]], P0[kids[0]]
        if not kids and j in clip.end_sites:
            o = clip.end_sites[j] @ Z_UP_TO_Y_UP  # the offset in the joint's frame, Z-up
            return P[:, j] + np.einsum("fab,b->fa", W[:, j], o), P0[j] + W0[j] @ o
        return None

    def aligned(j, b):
        """Whether joint j's bone points where body b's does in the rest poses (within 15 deg):
        then the joint's rotation from its rest carries over to the body."""
        kids = [c for c in children[j] if c in body_of]
        end = far_end(j) if not kids else None
        if len(kids) == 1:
            u, w = P0[kids[0]] - P0[j], ours[body_of[kids[0]]] - ours[b]
        elif end is not None:
            k = ch.body_names.index(b)
            u, w = end[1] - P0[j], matrix(x0[k, 3:]) @ end_site(ch, k + 1)
        else:
            return False
        u = yaw @ u
        return np.dot(u, w) > np.cos(np.radians(15)) * np.linalg.norm(u) * np.linalg.norm(w) > 0

    targets = []
    for j, b in body_of.items():
        targets.append(ik.Target(b, world(P[:, j]), orientation=rotation(j, b) if aligned(j, b) else None))
    # far ends of the feet and the head: their one child joint or end site
    for b in ("foot_l", "foot_r", "head"):
        end = far_end(joint_of[b]) if b in joint_of else None
        if end is not None:
            j = joint_of[b]
            far, far0 = end
            local = matrix(x0[ch.body_names.index(b), 3:]).T @ (world(far0 - P0[j]))
            targets.append(ik.Target(b, world(far), point=tuple(local)))
    # the root: its joint's orientation relative to the rest pose, carried onto the character's rest
    r = joint_of[root_body]
    quat = rotation(r, root_body)
    targets = [t for t in targets if t.body != root_body] + [ik.Target(root_body, world(P[:, r]), orientation=quat)]
    q0 = np.tile(ch.rest_pose()[0], (F, 1))
    if ch.free_root:
        q0[:, :3] = world(P[:, r]) - (ours[root_body] - ch.rest_pose()[0, :3])
        q0[:, 3:7] = quat
    res = ik.solve(ch, targets, q0=q0, dofs=ch.dof_names, iterations=iterations, device=device)
    return Retargeted(np.arange(F) * clip.frame_time, res.q, res.position_error.max(1), scale)
