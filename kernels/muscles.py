"""Muscle pairs (the paper's MusclePair / Muscle): one antagonistic pair per actuated DOF.

Muscle 0 pulls in the DOF's positive direction, muscle 1 in the negative one. For DOF
position p (rad or m) and velocity v:

* StrainF(p) = peak * fl(p): peak torque (N m) times the force-length curve
  fl = max(floor, 1 - 0.5 ((p - optimum) / width)^2), 1 at the optimum, 0.5 at +-width;
* VFC(v_s), v_s the muscle's shortening velocity (v for muscle 0, -v for muscle 1), Hill's
  force-velocity curve: (1 - x) / (1 + x / K) for x = v_s / vmax in [0, 1] (0 at vmax),
  1.5 - 0.5 (1 + x) / (1 - 7.56 x / K) when lengthening (x < 0, rising to about 1.5), K = 0.25;
* RelaxF(p): the passive muscle's elastic torque, pulling away from the limit it is
  stretched toward, k (exp(x / scale) - 1) with x the depth past (limit - margin), growing
  exponentially up to 2.5 scales past the limit and linearly beyond (muscle 0 resists the
  lower limit, muscle 1 the upper);
* strain in [0, 1] moves toward its target at most rise * dt up and fall * dt down per step.

The active muscle (AM) is chosen by the sign of the needed force; the other (PM) relaxes
toward 0 as fast as its fall rate allows, and AM's target strain is the one that the force
needs beyond the elastic forces and what PM still pulls. Where AM cannot relax fast enough for
a need that drops, PM takes up the excess (within its rise rate): the antagonist brakes.
RealF = AM.StrainF(p) AM.Strain AM.VFC(v) - PM.StrainF(p) PM.Strain PM.VFC(v)
        + PM.RelaxF(p) + AM.RelaxF(p).
Two refinements of DESIGN.md's formula (AM.StrainF AM.Strain AM.VFC + PM.RelaxF):
* PM's own active force. In DESIGN.md's pair a muscle can only relax at its fall rate, and a
  need that drops (a stance knee unloading at toe-off, a swing hip at the end of its swing)
  was met 80 ms late; a need that changed sign dropped the old muscle's force at once, which no
  muscle does. Both muscles pulling, a release is met at rise + fall (37.5 / s of full strength
  instead of 12.5 / s), a reversal passes at the same rate without a jump, and the
  co-contraction fades at the fall rate once the need is met
  (tests/test_simulation.py, the antagonist test). Co-contraction also stiffens the joint:
  both muscles' force-velocity damping acts. Measured on the walk plan played open loop in
  benchmarks/walk_plan.py over 8 plans (stride 0.4 to 0.8 m): 37 of 48 steps against 27; quiet
  stance (256 humanoids, 4 s, sigma 0.05 rad): 91.8 % upright against 89.8 %.
* AM.RelaxF: a muscle's parallel elastic element acts whether or not the muscle is active, and
  near a limit the active muscle can be the stretched one (a load pushing the joint past its
  limit, the muscle pulling back): without it a weak character's joints would have no limits
  there. Away from the limits it is zero.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward code only (kernels/__init__.py)


@wp.struct
class Muscles:
    """Per-DOF muscle parameters (peaks and relax_k per variant [V, nv]; others [nv])."""

    peak_pos: wp.array2d(dtype=float)
    peak_neg: wp.array2d(dtype=float)
    optimum: wp.array(dtype=float)
    width: wp.array(dtype=float)
    floor: wp.array(dtype=float)
    vmax: wp.array(dtype=float)
    rise: wp.array(dtype=float)
    fall: wp.array(dtype=float)
    relax_k: wp.array2d(dtype=float)
    relax_margin: wp.array(dtype=float)
    relax_scale: wp.array(dtype=float)
    lower: wp.array(dtype=float)
    upper: wp.array(dtype=float)


@wp.func
def force_length(mu: Muscles, k: int, p: float):
    x = (p - mu.optimum[k]) / mu.width[k]
    return wp.max(mu.floor[k], 1.0 - 0.5 * x * x)


HILL_K = wp.constant(0.25)  # Hill's curvature constant
ECC = wp.constant(7.56)  # the lengthening branch's steepness (Hill / FitzHugh)


@wp.func
def force_velocity_and_slope(mu: Muscles, k: int, v_short: float):
    """(VFC, d VFC / d v_short in s/rad or s/m, <= 0) at shortening velocity v_short."""
    x = v_short / mu.vmax[k]
    f = float(0.0)
    g = float(0.0)
    if x >= 1.0:
        f = 0.0
    elif x >= 0.0:
        a = 1.0 + x / HILL_K
        f = (1.0 - x) / a
        g = -(1.0 + 1.0 / HILL_K) / (a * a)
    else:
        a = 1.0 - ECC * x / HILL_K
        f = 1.5 - 0.5 * (1.0 + x) / a
        g = -0.5 * (1.0 + ECC / HILL_K) / (a * a)
    return wp.vec2(f, g / mu.vmax[k])


@wp.func
def relax(mu: Muscles, v: int, k: int, p: float, muscle: int):
    """RelaxF of muscle 0 (>= 0, near the lower limit) or 1 (<= 0, near the upper limit).

    Exponential from relax_margin inside the limit to 2.5 relax_scale past it, then linear
    with the slope reached there (C1), so that the stiffness stays finite for the step."""
    x = float(0.0)
    sign = float(1.0)
    if muscle == 0:
        x = mu.lower[k] + mu.relax_margin[k] - p
    else:
        x = p - mu.upper[k] + mu.relax_margin[k]
        sign = -1.0
    s = mu.relax_scale[k]
    xc = mu.relax_margin[k] + 2.5 * s
    r = float(0.0)
    if x > xc:
        e = wp.exp(xc / s)
        r = mu.relax_k[v, k] * (e - 1.0 + e * (x - xc) / s)
    elif x > 0.0:
        r = mu.relax_k[v, k] * (wp.exp(x / s) - 1.0)
    return sign * r


@wp.func
def muscle_pair(mu: Muscles, i: int, v: int, k: int, need: float, p: float, vel: float,
                strain: wp.array3d(dtype=float), dt: float, relaxed: int, damp: wp.array2d(dtype=float)):
    """The real force of DOF k for needed force ``need``; updates strain[i, k, :] in place.
    The active muscle's target strain is what the needed force asks of it beyond the
    elastic forces and the relaxing antagonist's pull; the antagonist brakes an active muscle
    that cannot relax fast enough (see the module docstring). A relaxed pair (a limp DOF)
    targets 0: both strains decay at the fall rate and only the elastic forces remain.
    damp[i, k] gets the force's damping, -d force / d vel >= 0 (N m s/rad or N s/m, from both
    muscles' force-velocity curves), for the step to integrate implicitly."""
    active = int(0)
    sign = float(1.0)
    peak = mu.peak_pos[v, k]
    peak_p = mu.peak_neg[v, k]  # the antagonist's
    if need < 0.0:
        active = 1
        sign = -1.0
        peak = mu.peak_neg[v, k]
        peak_p = mu.peak_pos[v, k]
    passive = 1 - active
    relax_force = relax(mu, v, k, p, 0) + relax(mu, v, k, p, 1)
    fl = force_length(mu, k, p)
    strain_f = peak * fl  # StrainF, N m or N
    strain_fp = peak_p * fl
    fv = force_velocity_and_slope(mu, k, sign * vel)
    fvp = force_velocity_and_slope(mu, k, -sign * vel)
    cap = strain_f * fv[0]
    capp = strain_fp * fvp[0]
    want = sign * (need - relax_force)  # >= 0 unless the elastic forces exceed the need
    if relaxed != 0:
        want = 0.0
    sa = strain[i, k, active]
    sp = strain[i, k, passive]
    # the antagonist relaxes as fast as it can; the agonist takes up what is left
    sp2 = wp.max(sp - mu.fall[k] * dt, 0.0)
    target = float(0.0)
    if cap > 0.0 and relaxed == 0:
        target = wp.clamp((want + capp * sp2) / cap, 0.0, 1.0)
    sa2 = wp.clamp(wp.clamp(target, sa - mu.fall[k] * dt, sa + mu.rise[k] * dt), 0.0, 1.0)
    # an agonist that cannot relax fast enough is braked by its antagonist
    excess = cap * sa2 - capp * sp2 - want
    if excess > 0.0 and capp > 0.0 and relaxed == 0:
        sp2 = wp.clamp(wp.min(sp2 + excess / capp, sp + mu.rise[k] * dt), 0.0, 1.0)
    strain[i, k, active] = sa2
    strain[i, k, passive] = sp2
    damp[i, k] = -strain_f * sa2 * fv[1] - strain_fp * sp2 * fvp[1]
    return sign * (cap * sa2 - capp * sp2) + relax_force


@wp.func
def strain_rate(mu: Muscles, k: int, before: float, after: float, dt: float):
    """How fast a strain changed in a step, as a share of its limit: the rise (up) or fall
    (down) rate of DOF k. At most 1 for every step of muscle_pair."""
    change = after - before
    if change > 0.0:
        return change / wp.max(mu.rise[k] * dt, 1.0e-12)
    return -change / wp.max(mu.fall[k] * dt, 1.0e-12)
