"""Batched inverse kinematics against forward kinematics: reachable, unreachable, limits."""

import numpy as np
import pytest

import warpanim as wa


@pytest.fixture(scope="module")
def poses(humanoid):
    """64 random poses within 60 % of every joint range, root at rest, and their FK."""
    rng = np.random.default_rng(11)
    q = np.tile(humanoid.rest_pose()[0], (64, 1))
    lo, hi = humanoid.dof_range[6:, 0], humanoid.dof_range[6:, 1]
    q[:, 7:] = rng.uniform(0.6 * lo, 0.6 * hi, (64, humanoid.nv - 6))
    return q, wa.dynamics.forward_kinematics(humanoid, q).astype(float)


def _fk_errors(ch, q, targets):
    x = wa.dynamics.forward_kinematics(ch, q).astype(float)
    from warpanim.rotations import matrix
    pos, rot = [], []
    for t in targets:
        k = ch.body_names.index(t.body)
        p = x[:, k, :3] + np.einsum("nab,b->na", matrix(x[:, k, 3:]), np.asarray(t.point, float))
        pos.append(np.linalg.norm(p - np.asarray(t.position, float), axis=1))
        if t.orientation is not None:
            d = np.abs(np.sum(x[:, k, 3:] * np.asarray(t.orientation, float), axis=1))
            rot.append(2 * np.arccos(np.clip(d, 0, 1)))
        else:
            rot.append(np.zeros(len(q)))
    return np.stack(pos, 1), np.stack(rot, 1)


def test_reachable_targets_are_met_within_a_millimetre(humanoid, poses, device):
    q, x = poses
    names = ["hand_r", "hand_l", "foot_l", "foot_r"]
    targets = [wa.ik.Target(b, x[:, humanoid.body_names.index(b), :3],
                            orientation=x[:, humanoid.body_names.index(b), 3:] if b.startswith("foot") else None)
               for b in names]
    start = np.tile(humanoid.rest_pose()[0], (len(q), 1))
    res = wa.ik.solve(humanoid, targets, q0=start, device=device)
    assert res.position_error.max() < 1e-3 and res.orientation_error.max() < 1e-2
    pos, rot = _fk_errors(humanoid, res.q, targets)  # forward kinematics agrees with what IK reports
    np.testing.assert_allclose(pos, res.position_error, atol=2e-5)
    assert pos.max() < 1e-3 and rot.max() < 1e-2
    lo, hi = humanoid.dof_range[6:, 0], humanoid.dof_range[6:, 1]
    assert np.all(res.q[:, 7:] >= lo - 1e-6) and np.all(res.q[:, 7:] <= hi + 1e-6)
    np.testing.assert_array_equal(res.q[:, :7], start[:, :7].astype(np.float32))  # the free root did not move


def test_a_point_of_a_body_and_the_root_when_allowed(humanoid, poses, device):
    q, x = poses
    k = humanoid.body_names.index("hand_r")
    from warpanim.rotations import matrix
    palm = np.array([0.0, 0.0, -0.08])
    goal = x[:, k, :3] + np.einsum("nab,b->na", matrix(x[:, k, 3:]), palm) + [0.3, 0.0, 0.0]  # 30 cm farther
    t = [wa.ik.Target("hand_r", goal, point=palm)]
    arm = wa.ik.solve(humanoid, t, q0=q, device=device)
    free = wa.ik.solve(humanoid, t, q0=q, dofs=humanoid.dof_names, device=device)  # the root may move
    assert free.position_error.max() < 1e-3  # moving the whole body reaches every one
    assert (arm.position_error[:, 0] > 1e-2).any()  # the arm alone cannot reach some
    pos, _ = _fk_errors(humanoid, free.q, t)
    np.testing.assert_allclose(pos, free.position_error, atol=2e-5)


def test_unreachable_targets_end_at_the_closest_reach(humanoid, device):
    ch = humanoid
    far = np.array([[3.0, -2.0, 1.4], [0.0, -5.0, 0.2], [-1.0, 0.0, 8.0]])
    res = wa.ik.solve(ch, [wa.ik.Target("hand_r", far)], device=device)
    assert np.isfinite(res.q).all()
    x = wa.dynamics.forward_kinematics(ch, res.q).astype(float)
    shoulder = x[:, ch.body_names.index("upper_arm_r"), :3]
    hand = x[:, ch.body_names.index("hand_r"), :3]
    reach = np.linalg.norm(far - shoulder, axis=1)
    arm = np.linalg.norm(hand - shoulder, axis=1)
    # the arm points at the target and is (nearly) straight: the error is the distance beyond its reach
    np.testing.assert_allclose(res.position_error[:, 0], np.linalg.norm(far - hand, axis=1), atol=2e-5)
    assert np.all(res.position_error[:, 0] < reach - arm + 0.05 * reach)
    rest = wa.dynamics.forward_kinematics(ch, ch.rest_pose()).astype(float)[0, ch.body_names.index("hand_r"), :3]
    assert np.all(res.position_error[:, 0] < np.linalg.norm(far - rest, axis=1))
    lo, hi = ch.dof_range[6:, 0], ch.dof_range[6:, 1]
    assert np.all(res.q[:, 7:] >= lo - 1e-6) and np.all(res.q[:, 7:] <= hi + 1e-6)


def test_ik_errors(humanoid):
    with pytest.raises(ValueError, match="'hand' is not a body"):
        wa.ik.solve(humanoid, [wa.ik.Target("hand", [0, 0, 1])])
    with pytest.raises(ValueError, match="at least one Target"):
        wa.ik.solve(humanoid, [])
    with pytest.raises(ValueError, match="different numbers of instances"):
        wa.ik.solve(humanoid, [wa.ik.Target("hand_r", np.zeros((3, 3)))], q0=np.zeros((2, humanoid.nq)))
    with pytest.raises(ValueError, match="non-zero quaternion"):
        wa.ik.solve(humanoid, [wa.ik.Target("hand_r", [0, 0, 1], orientation=[0, 0, 0, 0])])


def test_reach_movement_poses_its_keys_by_ik(humanoid, device):
    """The library's reach: its keys are the IK pose for the point, from each instance's own
    start (its body scale, heading and place); simulated, the muscles carry the palm there."""
    from warpanim.motions import library
    from warpanim.rotations import about_z, matrix, qmul, qrot
    reach = library()["reach"]
    ch = humanoid.with_variants(body_scale=[0.9, 1.0, 1.1])
    n = 3
    sim = wa.Simulation(ch, n, device=device)
    q = sim.q.copy()
    q[:, 3:7] = qmul(about_z(np.array([0.0, 0.6, -1.2])), q[:, 3:7])  # each turned its own way
    q[:, :2] += [[0, 0], [2, 1], [-1, 3]]
    sim.set_state(q, np.zeros((n, ch.nv)))
    target = np.array([[0.4, -0.25, 0.35], [0.35, -0.3, 0.2], [0.45, -0.1, 0.4]])  # character frame, m
    params = {"x": target[:, 0], "y": target[:, 1], "z": target[:, 2], "time": [0.8] * 3, "hold": [1.5] * 3}
    world = q[:, :3] + qrot(about_z(np.array([0.0, 0.6, -1.2])), target)
    # the keys: the IK pose reaches the point exactly (each with its own variant)
    state = wa.MovementState(ch, q, np.zeros((n, ch.nv)), np.zeros((n, 1), bool), np.zeros(n), np.arange(n))
    keys = reach.keys(np.zeros(n), state, {k: np.asarray(v, float) for k, v in params.items()})
    pose = q.copy()
    for dof, (t, v) in keys.items():
        pose[:, ch.qpos_column(dof)] = v[:, -1]
    palm = np.array([0.0, 0.0, -0.06])
    for i in range(n):
        x = wa.dynamics.forward_kinematics(ch.variant(i), pose[i:i + 1]).astype(float)[0, ch.body_names.index("hand_r")]
        assert np.linalg.norm(x[:3] + matrix(x[3:]) @ palm - world[i]) < 1e-3
    # simulated: the hand gets there through its muscles and holds
    sched = wa.Scheduler(sim, reach, params=params)
    sched.run(duration=1.6)
    x = wa.dynamics.forward_kinematics(ch, sim.q).astype(float)[:, ch.body_names.index("hand_r")]
    got = x[:, :3] + np.einsum("nab,b->na", matrix(x[:, 3:]), palm)
    assert np.all(sched.status == 0), [sched.why(i) for i in range(n)]
    assert np.linalg.norm(got - world, axis=1).max() < 0.05  # m, standing on its own muscles
