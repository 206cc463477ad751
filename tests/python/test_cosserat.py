import math
import threading

import numpy as np
import pytest
from scipy.integrate import solve_bvp

import ctrforce

INTEGRATORS = [ctrforce.CosseratIntegrator.RungeKutta, ctrforce.CosseratIntegrator.Adams]


def tight(integrator=ctrforce.CosseratIntegrator.RungeKutta):
    """Options for analytic comparisons: integration error far below the asserted tolerance."""
    o = ctrforce.CosseratOptions()
    o.integrator = integrator
    o.relative_tolerance, o.absolute_tolerance, o.residual_tolerance = 1e-11, 1e-13, 1e-10
    return o


def arc(kappa_x, kappa_y, s):
    k = math.hypot(kappa_x, kappa_y)
    ax, ay = kappa_x / k, kappa_y / k
    return np.array([ay * (1 - math.cos(k * s)) / k, -ax * (1 - math.cos(k * s)) / k, math.sin(k * s) / k])


def test_single_tube_arc_through_python():
    r = ctrforce.Robot([ctrforce.Tube(1e-3, 0.8e-3, 0.1, 0.2, 70e9, 26e9, 8.0)])
    res = ctrforce.CosseratSolver(r, tight()).solve(ctrforce.Actuation([0.4], [0.15]))
    assert res.converged()
    assert res.positions.shape == (len(res.s), 3)
    for s, p in zip(res.s, res.positions):
        assert np.linalg.norm(p - arc(-8 * math.sin(0.4), 8 * math.cos(0.4), s)) < 1e-9
    assert np.allclose(res.tip_position, res.positions[-1])


@pytest.mark.parametrize("integrator", INTEGRATORS, ids=["RungeKutta", "Adams"])
def test_two_tube_relative_twist_matches_independent_torsion_bvp(integrator):
    """Unloaded, fully overlapped curved tubes: psi = theta_2 - theta_1 obeys
    psi'' = c (1/GJ1 + 1/GJ2) sin psi, c = EI1 EI2 k1 k2 / (EI1 + EI2), psi'(beta) = 0 and the
    transmission (Robin) condition psi(0) = dalpha + psi'(0) [GJ1 (L2-b) + GJ2 (L1-b)] / (GJ1+GJ2)."""
    t1 = ctrforce.Tube(0.515e-3, 0.385e-3, 0.15, 0.12, 70e9, 26.31e9, 6.46)
    t2 = ctrforce.Tube(0.76e-3, 0.55e-3, 0.10, 0.12, 70e9, 26.31e9, 6.2)
    robot = ctrforce.Robot([t1, t2])
    beta, a1, a2 = 0.11, 0.2, 2.2
    res = ctrforce.CosseratSolver(robot, tight(integrator)).solve(ctrforce.Actuation([a1, a2], [beta, beta]))
    psi_model = res.twist[:, 1] - res.twist[:, 0]

    EI1, EI2 = t1.bending_stiffness, t2.bending_stiffness
    GJ1, GJ2 = t1.torsional_stiffness, t2.torsional_stiffness
    c = EI1 * EI2 * t1.precurvature * t2.precurvature / (EI1 + EI2) * (1 / GJ1 + 1 / GJ2)
    lever = (GJ1 * (t2.length - beta) + GJ2 * (t1.length - beta)) / (GJ1 + GJ2)

    def f(s, y):
        return np.vstack([y[1], c * np.sin(y[0])])

    def bc(y0, yL):
        return np.array([y0[0] - (a2 - a1) - lever * y0[1], yL[1]])

    s = np.linspace(0, beta, 50)
    sol = solve_bvp(f, bc, s, np.vstack([np.full_like(s, a2 - a1), np.zeros_like(s)]), tol=1e-10, max_nodes=100000)
    assert sol.success
    assert np.max(np.abs(psi_model - sol.sol(res.s)[0])) < 1e-6
    # the twist is not trivial: the relative angle changes along the robot
    assert np.ptp(psi_model) > 0.05


def test_loads_and_warm_start(table2_path):
    robot = ctrforce.load_robot(table2_path)
    solver = ctrforce.CosseratSolver(robot)
    q = ctrforce.Actuation([math.pi / 4, 0, 0], [0.2, 0.12, 0.06])
    loads = ctrforce.Loads.tip([0, 0.02, 0], 0.2)
    loads.add_point_force(0.1, [0.01, 0, 0]).add_distributed_force(0.0, 0.2, [0, 0, -0.05])
    cold = solver.solve(q, loads)
    warm = solver.solve(q, loads, guess=cold.unknowns)
    assert warm.iterations == 0
    assert np.allclose(warm.tip_position, cold.tip_position, atol=1e-12)
    assert np.allclose(cold.forces[0], [0.01, 0.02, -0.01])
    assert np.all(np.isnan(cold.torsion[cold.s > 0.1201, 1]))


def test_convergence_error_is_catchable(table2_path):
    robot = ctrforce.load_robot(table2_path)
    opts = ctrforce.CosseratOptions()
    opts.max_iterations = 1
    opts.continuation = False
    solver = ctrforce.CosseratSolver(robot, opts)
    with pytest.raises(ctrforce.ConvergenceError, match="did not converge: residual"):
        solver.solve(ctrforce.Actuation([0, 0, 0], [0.2, 0.12, 0.06]), ctrforce.Loads.tip([0, 0.3, 0], 0.2))


def test_bad_loads_raise_input_error(table2_path):
    solver = ctrforce.CosseratSolver(ctrforce.load_robot(table2_path))
    with pytest.raises(ctrforce.InputError, match="point force 1 at s = 0.3 is outside"):
        solver.solve(ctrforce.Actuation([0, 0, 0], [0.2, 0.12, 0.06]), ctrforce.Loads.tip([0, 0.1, 0], 0.3))


def test_parallel_python_threads_give_identical_results(table2_path):
    robot = ctrforce.load_robot(table2_path)
    configs = [ctrforce.Actuation([0.1 * k, -0.05 * k, 0.2], [0.2, 0.12, 0.06]) for k in range(6)]
    loads = ctrforce.Loads.tip([0, 0.01, 0], 0.2)
    serial = [ctrforce.CosseratSolver(robot).solve(q, loads).tip_position for q in configs]
    out = [None] * len(configs)

    def work(idx):
        solver = ctrforce.CosseratSolver(robot)  # one solver (workspace) per thread
        for k in idx:
            out[k] = solver.solve(configs[k], loads).tip_position

    threads = [threading.Thread(target=work, args=(range(i, len(configs), 2),)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(serial, out):
        assert np.allclose(a, b, atol=1e-12)
