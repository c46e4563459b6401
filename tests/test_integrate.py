"""Semi-implicit Euler on the passive humanoid: free fall and angular momentum converge at first order."""

import numpy as np
import warp as wp

from warpanim.check import _com_and_angmom, initial_states, run_check
from warpanim.kernels.dynamics import make_data
from warpanim.kernels.integrate import passive_step_kernel


def _simulate(ch, q0, qd0, dt, duration, device):
    m = ch.device_model(device)
    n = len(q0)
    q = wp.array(q0.astype(np.float32), dtype=float, device=device)
    qd = wp.array(qd0.astype(np.float32), dtype=float, device=device)
    qdd = wp.zeros((n, ch.nv), dtype=float, device=device)
    args = [m, make_data(m, n, device), q, qd, wp.zeros((1, 1, 1), dtype=float, device=device), 0, qdd, dt]
    for _ in range(int(round(duration / dt))):
        wp.launch(passive_step_kernel, dim=n, inputs=args, device=device)
    return q.numpy().astype(float), qd.numpy().astype(float)


def test_free_fall_converges_to_ballistic_motion(humanoid, device):
    q0, qd0 = initial_states(humanoid, 4, np.random.default_rng(3))
    c0, v0, L0 = _com_and_angmom(humanoid, q0, qd0)
    T = 0.2
    errs = []
    for dt in (2e-3, 5e-4):
        q, qd = _simulate(humanoid, q0, qd0, dt, T, device)
        c, _, L = _com_and_angmom(humanoid, q, qd)
        com = np.linalg.norm(c - (c0 + v0 * T + 0.5 * humanoid.gravity * T**2), axis=1).max()
        mom = (np.linalg.norm(L - L0, axis=1) / np.linalg.norm(L0, axis=1)).max()
        errs.append((com, mom))
    (com1, mom1), (com2, mom2) = errs
    # first order: a 4x smaller step gives about 4x smaller errors (float32 floor allowed)
    assert com2 < com1 / 3 and mom2 < mom1 / 3
    assert com2 < 2e-3 and mom2 < 5e-3


def test_demo_runs_and_reports(capsys, device):
    s = run_check(instances=8, duration=0.05, device=device)
    out = capsys.readouterr().out
    assert "8 passive humanoids" in out and "failed instances  0" in out
    assert s["non_finite"] == 0 and s["com_deviation_m"] < 0.01 and s["angmom_drift"] < 0.05


def test_cli_check(capsys):
    from warpanim.cli import main
    assert main(["check", "--instances", "4", "--duration", "0.02", "--device", "cpu"]) == 0
    assert "4 passive humanoids" in capsys.readouterr().out
