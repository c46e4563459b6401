"""The gait plan's geometry (motions/gait.py) against closed-form and brute-force references."""

import numpy as np

from warpanim.motions.gait import TOE, heel_off


def _rolled(ank, toe, beta):
    """The ankle [n, 3] after its foot rolls by beta [n] rad about the sole's toe edge (brute force)."""
    edge = ank + [toe[0], 0.0, -toe[1]]
    off = np.array([-toe[0], 0.0, toe[1]])  # the ankle from the edge, flat foot
    c, s = np.cos(beta), np.sin(beta)
    return edge + np.stack([c * off[0] + s * off[2], 0 * beta, -s * off[0] + c * off[2]], 1)


def test_heel_off_is_the_least_roll_that_brings_the_ankle_within_reach():
    """Rolled ankles are at the reach from the hip; a roll a little less leaves them beyond it, on
    a dense grid of rolls from 0 (so even where the distance first falls within reach and then
    out again); ankles within reach, or of a swing leg, stay; a reach no roll up to 1 rad gives
    rolls 1 rad."""
    rng = np.random.default_rng(0)
    n, reach = 4000, 0.8
    hip = np.array([[0.0, 0.0, 0.85]])
    ank = np.stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.1, 0.1, n), rng.uniform(0.0, 0.15, n)], 1)
    stance = rng.random(n) < 0.8
    for toe in (TOE, 0.85 * TOE, 1.15 * TOE):
        out, beta = heel_off(ank, hip, reach, stance, toe)
        dist0 = np.linalg.norm(ank - hip, axis=1)
        keep = ~stance | (dist0 <= reach)
        assert np.all(beta[keep] == 0.0) and np.array_equal(out[keep], ank[keep])
        np.testing.assert_allclose(out, _rolled(ank, toe, beta), atol=1e-12)
        grid = np.linspace(0.0, 1.0, 1001)
        far = np.stack([np.linalg.norm(_rolled(ank, toe, np.full(n, b)) - hip, axis=1) > reach for b in grid], 1)
        first = np.where(far.all(1), 1.0, grid[np.argmin(far, 1)])  # the first grid roll within reach
        rolled = ~keep
        assert np.all(np.abs(beta[rolled] - first[rolled]) <= grid[1] + 1e-12)
        inside = rolled & (beta < 1.0)
        assert inside.sum() > 200
        np.testing.assert_allclose(np.linalg.norm(out[inside] - hip, axis=1), reach, atol=1e-9)
        assert np.all(far.all(1)[rolled & (beta == 1.0)])
