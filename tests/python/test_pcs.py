import math

import numpy as np

import ctrforce


def test_pcs_model_through_python(table2_path):
    robot = ctrforce.load_robot(table2_path)
    q = ctrforce.Actuation([math.pi / 4, 0, 0], [0.2, 0.12, 0.06])
    model = ctrforce.PcsModel(robot, [1.0], [0.5, 1.0])
    state, tau0 = model.solve(q, np.array([[0.0, 0.02, 0.0]]))
    assert state.converged and np.max(np.abs(state.tau_L)) < 1e-8
    assert state.sensor_points.shape == (2, 3)
    exact = ctrforce.CosseratSolver(robot).solve(q, ctrforce.Loads.tip([0, 0.02, 0], 0.2))
    assert np.linalg.norm(state.tip_position - exact.tip_position) < 0.005 * 0.2
    J = model.jacobians(q, np.array([[0.0, 0.02, 0.0]]), tau0)
    assert J.J_tauF.shape == (3, 3) and J.J_PF.shape == (6, 3) and J.J_Pq.shape == (6, 6)


def test_lyapunov_and_gain_from_python():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6))
    C = rng.standard_normal((3, 6))
    Q = np.eye(6)
    X = ctrforce.solve_lyapunov(A - 4 * np.eye(6), Q)
    assert np.allclose((A - 4 * np.eye(6)).T @ X + X @ (A - 4 * np.eye(6)), Q, atol=1e-10)
    theta = max(1.0, -np.linalg.eigvals(A).real.min() + 0.5)
    g = ctrforce.observer_gain(A, C, theta)
    assert np.linalg.eigvals(A - g.L @ C).real.max() <= -theta * (1 - 1e-8)
