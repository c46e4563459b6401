"""Unit quaternions (w, x, y, z), vectorised over leading axes, as MuJoCo orders them."""

from __future__ import annotations

import numpy as np


def qmul(a, b):
    """The product a b (apply b, then a)."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(a, float), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)


def qconj(q):
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def qrot(q, v):
    """v rotated by q."""
    v = np.asarray(v, float)
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], -1)
    return qmul(qmul(q, qv), qconj(q))[..., 1:]


def heading(q):
    """Yaw [...] (rad, about +Z) of quaternions q [..., 4] (wxyz): where their +X points, seen from above."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def about_z(angle):
    """Rotations by angle [...] (rad) about +Z."""
    angle = np.asarray(angle, float)
    z = np.zeros_like(angle)
    return np.stack([np.cos(angle / 2), z, z, np.sin(angle / 2)], -1)


def about_y(angle):
    angle = np.asarray(angle, float)
    z = np.zeros_like(angle)
    return np.stack([np.cos(angle / 2), z, np.sin(angle / 2), z], -1)


def matrix(q):
    """Rotation matrices [..., 3, 3]."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def pose(x):
    """4x4 transform from a pose (xyz, quaternion wxyz)."""
    T = np.eye(4)
    T[:3, :3] = matrix(x[3:7])
    T[:3, 3] = x[:3]
    return T


def quat_from_matrix(R):
    """Unit quaternions (w >= 0) of rotation matrices [..., 3, 3] (Shepperd's method: from
    the largest of w, x, y, z, so it is exact for every rotation)."""
    R = np.asarray(R, float)
    t = np.stack([1 + R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2], 1 + R[..., 0, 0] - R[..., 1, 1] - R[..., 2, 2],
                  1 - R[..., 0, 0] + R[..., 1, 1] - R[..., 2, 2], 1 - R[..., 0, 0] - R[..., 1, 1] + R[..., 2, 2]], -1)
    k = np.argmax(t, -1)[..., None]
    s = np.sqrt(np.maximum(np.take_along_axis(t, k, -1), 1e-300)) * 2  # 4 |component k|
    a, b, c = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    d, e, f = R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1]
    cand = np.stack([np.stack([t[..., 0], a, b, c], -1), np.stack([a, t[..., 1], d, e], -1),
                     np.stack([b, d, t[..., 2], f], -1), np.stack([c, e, f, t[..., 3]], -1)], -2)
    q = np.take_along_axis(cand, k[..., None], -2)[..., 0, :] / s
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)
