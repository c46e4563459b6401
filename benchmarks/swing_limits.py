"""Can the built-in humanoid's hip muscles swing a leg fast enough for issue 5's walking range?

    python benchmarks/swing_limits.py [--variants 1024] [--no-results]

The variants are the capability benchmark's walk (same seed): stride S ~ U(0.4, 0.8) m, step
time T ~ U(0.45, 0.65) s, body scale s ~ U(0.85, 1.15). For each, a lower bound on the time the
swing leg needs, from the hip muscles alone:

* the swing leg is one rigid body turning about the hip (hip_flex), with the knee folded at
  KNEE rad, the least inertia of the poses tried (MuJoCo mj_fullM and qfrc_bias on the MJCF:
  inertia about the hip axis and gravity torque, scaled by s^5 and s^4 like
  Character.with_variants; muscle strength does not scale with the body);
* it starts at hip angle -a, a = asin(S / (2 L)), L the hip-to-ankle length, moving with the
  foot at rest on the ground (angular velocity -v cos(a) / L, v = S / T, the pelvis' speed), and
  must reach +a: "reach" at any speed, "land" with the same angular velocity as it started (the
  foot at rest again when it touches);
* the hip torque is the muscles' most, warpanim's model (kernels/muscles.py): the flexors'
  peak (N m) times the force-length and force-velocity (Hill, K = 0.25) curves, full strain
  from the start (no activation delay), then the extensors' to brake ("land": the switch time
  found by bisection, the time-optimal bang-bang swing of a 1-DOF plant);
* the time it may take: the whole step T (no double support), the most a gait allows.

So a variant marked infeasible cannot be walked by any controller with these muscles (a folded
knee, the knee's own work and the stance leg are all left out in the swing's favour).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import mujoco
import numpy as np

import warpanim as wa
from warpanim.motions.legs import segments
from warpanim.muscles import muscle_table

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from report import report  # noqa: E402

KNEE = 1.2  # rad: the swing leg's knee flexion (of 0, 0.6 and 1.2 rad, the least hip inertia)
DT = 2.5e-4  # s: integration step
K = 0.25  # Hill's constant of kernels/muscles.py


def leg_about_hip(ch, knee):
    """(inertia kg m^2, hip angles [rad], gravity torque at them [N m]) of the left leg about its
    hip, the knee at ``knee`` rad (the inertia about the hip axis does not depend on its angle)."""
    m = mujoco.MjModel.from_xml_path(ch.source)
    d = mujoco.MjData(m)
    hip, kn = m.joint("hip_flex_l"), m.joint("knee_flex_l")
    grid = np.linspace(-1.2, 1.2, 49)
    bias = []
    for th in grid:
        d.qpos[:] = m.qpos0
        d.qpos[hip.qposadr[0]], d.qpos[kn.qposadr[0]] = th, knee
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        bias.append(d.qfrc_bias[hip.dofadr[0]])  # the torque that holds the leg against gravity
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return float(M[hip.dofadr[0], hip.dofadr[0]]), grid, np.array(bias)


def most_torque(mu, k, th, om, flex):
    """The flexors' (flex) or extensors' largest torque at angle th and velocity om, N m (signed)."""
    x = (th - mu["optimum"][k]) / mu["width"][k]
    fl = np.maximum(mu["floor"][k], 1.0 - 0.5 * x * x)
    xs = (om if flex else -om) / mu["vmax"][k]  # the muscle's shortening speed / vmax
    fv = np.where(xs >= 1.0, 0.0, np.where(xs >= 0.0, (1.0 - xs) / (1.0 + xs / K),
                                           1.5 - 0.5 * (1.0 + xs) / (1.0 - 7.56 * xs / K)))
    return (mu["peak_pos"][0, k] if flex else -mu["peak_neg"][0, k]) * fl * fv


def swing(mu, k, inertia, grid, bias, a, om0, s, t_switch, t_max):
    """Flexors for t_switch s, then extensors until the leg is back to om0 (or t_max).
    Returns (angle reached, time taken) [n]."""
    th, om, t = -a.copy(), om0.copy(), np.zeros_like(a)
    done = np.zeros(len(a), bool)
    I, g = inertia * s ** 5, s ** 4
    while not done.all():
        flex = t < t_switch
        tau = most_torque(mu, k, th, om, True) * flex + most_torque(mu, k, th, om, False) * ~flex
        acc = (tau - g * np.interp(th, grid, bias)) / I
        live = ~done
        om = np.where(live, om + acc * DT, om)
        th = np.where(live, th + om * DT, th)
        t = np.where(live, t + DT, t)
        done |= (~flex & (om <= om0)) | (t >= t_max) | (flex & (t_switch >= t_max) & (th >= a))
    return th, t


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--variants", type=int, default=1024)
    p.add_argument("--no-results", action="store_true")
    args = p.parse_args(argv)
    n = args.variants
    rng = np.random.default_rng(1)  # as benchmarks/capability.py's walk_setup
    S, T, s = rng.uniform(0.4, 0.8, n), rng.uniform(0.45, 0.65, n), rng.uniform(0.85, 1.15, n)
    ch = wa.load_character("humanoid")
    mu, k = muscle_table(ch), ch.dof_index("hip_flex_l")
    inertia, grid, bias = leg_about_hip(ch, KNEE)
    l1, l2, _ = segments(ch.with_variants(body_scale=s), np.arange(n))
    L = l1 + l2  # hip to ankle, m
    a = np.arcsin(np.clip(S / (2 * L), 0.0, 0.99))
    om0 = -(S / T) * np.cos(a) / L
    t_max = np.full(n, 2.0)
    _, t_reach = swing(mu, k, inertia, grid, bias, a, om0, s, t_max, t_max)  # flexors all the way
    lo, hi = np.zeros(n), t_reach.copy()
    for _ in range(30):  # the least switch time whose braked swing still gets to +a
        mid = 0.5 * (lo + hi)
        th, _ = swing(mu, k, inertia, grid, bias, a, om0, s, mid, t_max)
        lo, hi = np.where(th >= a, lo, mid), np.where(th >= a, mid, hi)
    _, t_land = swing(mu, k, inertia, grid, bias, a, om0, s, hi, t_max)
    ok_reach, ok_land = t_reach <= T, t_land <= T
    fast = S / T > np.median(S / T)
    lines = [f"Swing leg, {n:,} walk variants of benchmarks/capability.py (stride U(0.4, 0.8) m, step U(0.45, 0.65) s, "
             f"body scale U(0.85, 1.15)); leg inertia {inertia:.3f} kg m^2 about the hip at scale 1 (knee {KNEE} rad, "
             f"MuJoCo); hip flexors {mu['peak_pos'][0, k]:.0f} N m, extensors {mu['peak_neg'][0, k]:.0f} N m, "
             f"vmax {mu['vmax'][k]:.0f} rad/s.", "",
             "| swing must | feasible (time needed <= step time) | slower half (S/T below median) | faster half | "
             "time needed / step time (median, 90th pct) |", "|---|---|---|---|---|"]
    for name, ok, tt in (("reach the landing angle", ok_reach, t_reach), ("reach it and land (foot at rest)", ok_land, t_land)):
        r = tt / T
        lines.append(f"| {name} | {100 * ok.mean():.1f} % | {100 * ok[~fast].mean():.1f} % | {100 * ok[fast].mean():.1f} % | "
                     f"{np.median(r):.2f}, {np.percentile(r, 90):.2f} |")
    worst = np.argmax(t_land / T)
    lines += ["", f"Hardest variant: stride {S[worst]:.2f} m, step {T[worst]:.2f} s, scale {s[worst]:.2f}: "
              f"needs {t_land[worst]:.3f} s to land the swing in a {T[worst]:.3f} s step."]
    about = ("a lower bound on the swing time from the hip muscles (benchmarks/swing_limits.py docstring): "
             "a variant it marks infeasible cannot be walked with these muscles (issue 5).")
    report("swing limits", "CPU (numpy)", "swing_limits.py", argv if argv is not None else sys.argv[1:],
           about, lines, save=not args.no_results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
