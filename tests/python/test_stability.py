"""Elastic stability from Python and the CLI: the issue's planar two-tube case (20 g hung at
alpha = 0 is unstable, 5 g is stable), branch selection, all equilibria, and the simulator's
stable truth with its snap columns."""

import subprocess

import numpy as np
import pytest

import ctrforce


@pytest.fixture()
def robot_file(tmp_path, table1_path):
    """The two-tube prototype (robots/paper_table1.toml) with both precurvatures +5 %."""
    text = open(table1_path).read()
    assert "precurvature = 6.46" in text and "precurvature = 6.2\n" in text
    p = tmp_path / "robot.toml"
    p.write_text(
        text.replace("precurvature = 6.46", "precurvature = 6.783").replace(
            "precurvature = 6.2\n", "precurvature = 6.51\n"
        )
    )
    return p


def hung(mass, length=0.095):
    return ctrforce.Loads.tip([-9.81 * mass, 0, 0], length)


def test_results_report_stability_and_energy(robot_file):
    robot = ctrforce.load_robot(str(robot_file))
    q = ctrforce.Actuation([0, 0], [0.095, 0.055])
    options = ctrforce.CosseratOptions()
    options.stable_branch = False
    solver = ctrforce.CosseratSolver(robot, options)
    light = solver.solve(q, hung(0.005))
    assert light.stable and light.stability.margin > 0 and light.stability.conjugate_points == 0
    planar = solver.solve(q, hung(0.02))
    assert abs(planar.tip[1]) < 1e-9
    assert not planar.stable and planar.stability.margin < 0 and planar.stability.conjugate_points == 1
    assert "stable=False" in repr(planar.stability)
    found = solver.equilibria(q, hung(0.02))
    assert len(found) >= 3
    energies = [e.energy for e in found]
    assert energies == sorted(energies)
    stable = [e for e in found if e.stable]
    assert len(stable) == 2 and all(e.energy < planar.energy for e in stable)
    assert np.isclose(stable[0].tip[1], -stable[1].tip[1], atol=1e-6)  # mirror images


def test_default_solve_returns_a_stable_branch(robot_file):
    robot = ctrforce.load_robot(str(robot_file))
    q = ctrforce.Actuation([0, 0], [0.095, 0.055])
    r = ctrforce.CosseratSolver(robot).solve(q, hung(0.02))
    assert r.stable and abs(r.tip[1]) > 5e-3
    shape = ctrforce.shape(robot, q, hung(0.02))
    assert shape.stability.stable and np.isfinite(shape.energy)
    pcs = ctrforce.shape(robot, q, hung(0.02), ctrforce.ShapeModelKind.Pcs)
    assert not pcs.stability.computed
    every = ctrforce.equilibria(robot, q, hung(0.02))
    assert sum(e.stability.stable for e in every) == 2


def run(cli, *args):
    return subprocess.run([cli, *args], capture_output=True, text=True, timeout=300)


def test_shape_cli_prints_stability_and_all_equilibria(cli, robot_file, tmp_path):
    args = ["shape", "--robot", str(robot_file), "--alpha", "0,0", "--beta", "0.095,0.055", "--tip-force"]
    p = run(cli, *args, "-0.1962,0,0", "--out", str(tmp_path / "s.csv"), "--all-equilibria")
    assert p.returncode == 0, p.stderr
    first, count, *rows = p.stdout.strip().splitlines()
    assert "stable, stability margin" in first and "UNSTABLE" not in first
    assert count.startswith("3 equilibria found")
    assert sum("UNSTABLE" in r for r in rows) == 1 and sum("J  stable" in r for r in rows) == 2
    p = run(cli, *args, "-0.1962,0,0", "--out", str(tmp_path / "s.csv"), "--any-branch")
    assert p.returncode == 0, p.stderr
    assert "UNSTABLE, stability margin -" in p.stdout
    tip_y = float(p.stdout.split()[3])
    assert abs(tip_y) < 1e-9  # the planar equilibrium Newton finds
    p = run(cli, *args, "-0.1962,0,0", "--model", "pcs", "--all-equilibria")
    assert p.returncode != 0 and "--all-equilibria" in p.stderr


def test_simulated_log_has_stability_and_snap_columns(cli, robot_file, tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text(
        "samples = 20\nsensors = [1.0]\n[path]\nwaypoints = [[0, 0, 0.095, 0.055], [0.4, 0.1, 0.1, 0.056]]\n"
        '[[load]]\ntype = "mass"\nmass = 0.02\n'
    )
    log = tmp_path / "log.csv"
    p = run(cli, "simulate", "--robot", str(robot_file), "--scenario", str(sc), "--out", str(log))
    assert p.returncode == 0, p.stderr
    header = log.read_text().splitlines()[0].split(",")
    assert header[-3:] == ["true_stability_margin", "true_snap", "true_snap_energy"]
    data = np.loadtxt(log, delimiter=",", skiprows=1)
    assert np.all(data[:, -3] > 0) and np.all(data[:, -2] == 0)
    assert abs(data[0, header.index("true_tip_y")]) > 5e-3  # started twisted, not planar
    # The log still feeds the estimator (extra columns are ignored).
    p = run(cli, "estimate", "--robot", str(robot_file), "--log", str(log), "--out", str(tmp_path / "e.csv"))
    assert p.returncode == 0, p.stderr


def test_warm_path_carries_verdicts_that_fresh_tests_confirm(robot_file):
    """Along a warm path most verdicts are carried (stability.carried), each equal to a fresh
    test's; stability_reuse = False tests every solution."""
    robot = ctrforce.load_robot(str(robot_file))
    fresh = ctrforce.CosseratOptions()
    fresh.stability_reuse = False
    path, every = ctrforce.CosseratSolver(robot), ctrforce.CosseratSolver(robot, fresh)
    a = b = None
    carried = 0
    for alpha in np.linspace(0.5, 1.5, 40):
        q = ctrforce.Actuation([alpha, 0], [0.095, 0.055])
        a = path.solve(q, hung(0.005)) if a is None else path.solve(q, hung(0.005), a.unknowns)
        b = every.solve(q, hung(0.005)) if b is None else every.solve(q, hung(0.005), b.unknowns)
        assert not b.stability.carried
        assert a.stable == b.stable
        carried += a.stability.carried
        if a.stability.carried:
            assert "carried=True" in repr(a.stability)
    assert 20 <= carried < 40
