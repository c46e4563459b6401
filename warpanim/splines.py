"""The ideal trajectories' splines in float64 on the host: C2 cubic splines through keys,
vectorised over instances. The simulation fits them on the device (kernels/splines.py,
``fit_keys_kernel``, float32); this is its reference, and what key extraction (extract.py)
evaluates.

A spline starts from the DOF's current actual state (position and velocity at t = 0, "now")
and passes through the keys ⟨t_k, p_k⟩; it ends at rest on the last key (end slope 0), as
DESIGN.md says of the ideal state past the last key. Interior knots are C2: a clamped cubic
spline, solved for the knot slopes (one tridiagonal system per instance).
"""

from __future__ import annotations

import numpy as np


def clamped_cubic(t: np.ndarray, p: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """Coefficients [N, K, 4] (a, b, c, d of a + b u + c u^2 + d u^3, u from each knot) of the
    C2 cubic spline through knots t [N, K+1] (increasing), values p [N, K+1], start slope v0 [N]
    and end slope 0."""
    h = np.diff(t, axis=1)  # [N, K]
    delta = np.diff(p, axis=1) / h
    K = h.shape[1]
    # slopes m_0..m_K: m_0 = v0, m_K = 0; interior rows j = 1..K-1 (tridiagonal, diagonally
    # dominant, solved by the Thomas algorithm): h_j m_{j-1} + 2(h_{j-1}+h_j) m_j + h_{j-1} m_{j+1} = r_j
    m = np.zeros((len(h), K + 1))
    m[:, 0] = v0
    if K > 1:
        a, b, c = h[:, 1:], 2 * (h[:, :-1] + h[:, 1:]), h[:, :-1]
        r = 3 * (h[:, 1:] * delta[:, :-1] + h[:, :-1] * delta[:, 1:])
        r[:, 0] -= a[:, 0] * m[:, 0]
        cp, rp = np.empty_like(b), np.empty_like(r)
        cp[:, 0], rp[:, 0] = c[:, 0] / b[:, 0], r[:, 0] / b[:, 0]
        for j in range(1, K - 1):
            den = b[:, j] - a[:, j] * cp[:, j - 1]
            cp[:, j], rp[:, j] = c[:, j] / den, (r[:, j] - a[:, j] * rp[:, j - 1]) / den
        m[:, K - 1] = rp[:, -1]
        for j in range(K - 2, 0, -1):
            m[:, j] = rp[:, j - 1] - cp[:, j - 1] * m[:, j + 1]
    m0, m1 = m[:, :-1], m[:, 1:]
    return np.stack([p[:, :-1], m0, (3 * delta - 2 * m0 - m1) / h, (m0 + m1 - 2 * delta) / h**2], axis=-1)


def from_state(p0, v0, times, values) -> tuple[np.ndarray, np.ndarray]:
    """The ideal trajectory of a DOF as warpanim builds it: from its state (p0 [N], v0 [N]) now
    through keys at times [N, K] (s from now) with values [N, K], at rest on the last. Returns
    knots [N, K+1] (s from now, starting at 0) and coefficients [N, K, 4]."""
    knots = np.hstack([np.zeros((len(times), 1)), times])
    return knots, clamped_cubic(knots, np.hstack([np.asarray(p0, float)[:, None], values]), v0)


def values_at(t: np.ndarray, p0: float, v0: float, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """One DOF's ideal trajectory (``from_state``) at times t [F] (s from now): the spline, then
    the last key's value held."""
    knots, coef = from_state([p0], [v0], np.asarray(times, float)[None], np.asarray(values, float)[None])
    knots, coef = knots[0], coef[0]
    s = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(times) - 1)
    u = t - knots[s]
    a, b, c, d = coef[s].T
    return np.where(t >= times[-1], values[-1], a + b * u + c * u * u + d * u**3)


def evaluate(coef: np.ndarray, t: np.ndarray, x: float) -> np.ndarray:
    """Reference evaluation (p, p', p'') [N, 3] of splines at local time x; for the tests."""
    out = np.zeros((len(coef), 3))
    for i in range(len(coef)):
        s = max(int(np.searchsorted(t[i], x, side="right")) - 1, 0)
        s = min(s, coef.shape[1] - 1)
        a, b, c, d = coef[i, s]
        u = x - t[i, s]
        out[i] = (a + b * u + c * u * u + d * u**3, b + 2 * c * u + 3 * d * u * u, 2 * c + 6 * d * u)
    return out
