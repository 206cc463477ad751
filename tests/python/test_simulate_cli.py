import subprocess

import numpy as np


def run(cli, *args, cwd=None):
    return subprocess.run([cli, *args], capture_output=True, text=True, timeout=300, cwd=cwd)


SCENARIO = """name = "reduced constant tip force"
samples = 120
dt = 0.01
sensors = [1.0]
[path]
waypoints = [[0.7853981633974483, 0.0, 0.0, 0.2, 0.12, 0.06],
             [1.0471975511965976, 0.6283185307179586, -1.0471975511965976, 0.21, 0.14, 0.07]]
[[load]]
type = "tip"
force = [0.0, 0.03, 0.0]
"""


def test_simulate_then_estimate_round_trip(cli, table2_path, tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    log = tmp_path / "log.csv"
    p = run(cli, "simulate", "--robot", table2_path, "--scenario", str(sc), "--out", str(log))
    assert p.returncode == 0, p.stderr
    lines = log.read_text().strip().splitlines()
    header = lines[0].split(",")
    assert header[:10] == ["t", "alpha_1", "alpha_2", "alpha_3", "beta_1", "beta_2", "beta_3", "x_1", "y_1", "z_1"]
    assert "true_fy" in header and "true_tip_x" in header
    assert len(lines) == 121
    est = tmp_path / "est.csv"
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--out", str(est))
    assert p.returncode == 0, p.stderr
    rows = [line.split(",") for line in est.read_text().strip().splitlines()]
    status = rows[0].index("status")
    assert all(r[status] == "ok" for r in rows[1:])
    names = [h for j, h in enumerate(rows[0]) if j != status]
    data = np.array([[float(v) for j, v in enumerate(r) if j != status] for r in rows[1:]])
    truth = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert data.shape[0] == 120
    assert np.linalg.norm(data[-1, 1:4] - [0, 0.03, 0]) < 0.05 * 0.03
    tip_true = truth[:, header.index("true_tip_x") : header.index("true_tip_x") + 3]
    tip = names.index("tip_x")
    assert np.linalg.norm(data[-1, tip : tip + 3] - tip_true[-1]) < 0.005 * 0.21


def test_simulate_with_a_truth_robot_records_the_truths_physics(cli, table2_path, tmp_path):
    """--truth-robot: the columns follow --robot, the physics the truth (here every precurvature
    10 % higher): the log's first tip is the truth's Cosserat tip under the scenario's load."""
    import ctrforce

    nominal = ctrforce.load_robot(table2_path)
    tubes = [
        ctrforce.Tube(
            t.outer_diameter,
            t.inner_diameter,
            t.straight_length,
            t.curved_length,
            t.youngs_modulus,
            t.shear_modulus,
            1.1 * t.precurvature,
        )
        for t in nominal.tubes
    ]
    truth = ctrforce.Robot(tubes, list(nominal.sensor_fractions), "truth")
    (tmp_path / "truth.toml").write_text(ctrforce.format_robot_toml(truth))
    (tmp_path / "s.toml").write_text(SCENARIO.replace("samples = 120", "samples = 3"))
    logs = {}
    for name, extra in (("nominal", []), ("truth", ["--truth-robot", str(tmp_path / "truth.toml")])):
        p = run(cli, "simulate", "--robot", table2_path, "--scenario", str(tmp_path / "s.toml"), *extra)
        assert p.returncode == 0, p.stderr
        logs[name] = p.stdout.splitlines()
    header = logs["truth"][0].split(",")
    assert header == logs["nominal"][0].split(",")
    i = header.index("true_tip_x")
    tips = {k: np.array([float(v) for v in lines[1].split(",")[i : i + 3]]) for k, lines in logs.items()}
    q = ctrforce.Actuation([0.7853981633974483, 0.0, 0.0], [0.2, 0.12, 0.06])
    loads = ctrforce.Loads.tip(np.array([0.0, 0.03, 0.0]), q.beta[0])
    expected = ctrforce.shape(truth, q, loads).tip
    np.testing.assert_allclose(tips["truth"], expected, atol=1e-6)
    assert np.linalg.norm(tips["truth"] - tips["nominal"]) > 3e-3  # 10 % more curvature: 4.6 mm here


def test_simulate_errors(cli, table2_path, table1_path, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.replace("samples = 120", "smaples = 120"))
    p = run(cli, "simulate", "--robot", table2_path, "--scenario", str(bad))
    assert p.returncode != 0 and p.stderr.strip() == f"error: {bad}:2: unknown key 'smaples'"
    good = tmp_path / "s.toml"
    good.write_text(SCENARIO)
    p = run(cli, "simulate", "--robot", table1_path, "--scenario", str(good))
    assert p.returncode != 0 and "waypoint 1 has 6 values, expected 4" in p.stderr


def test_demo_runs_without_files(cli, table2_path, tmp_path):
    p = run(cli, "demo", "--out-dir", str(tmp_path / "d"), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "true tip force" in out and "estimated (mean of the last quarter)" in out
    pcc = float(out.split("tip error, unloaded PCC model (of beta_1)")[1].split("%")[0])
    # The demo runs the default estimator and says which (the iekf, not the paper's kpcs).
    assert "KPCS" not in out
    tip = float(out.split("tip error, iekf estimate (of beta_1)")[1].split("%")[0])
    err = float(out.split("force magnitude error")[1].split("%")[0])
    assert 25 < pcc < 35 and tip < 0.5 and err < 5
    # Its estimates.csv has the columns `ctrforce estimate` writes for the same method (error bars).
    demo_header = (tmp_path / "d" / "estimates.csv").read_text().splitlines()[0]
    est = tmp_path / "est.csv"
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(tmp_path / "d" / "log.csv"), "--out", str(est))
    assert p.returncode == 0, p.stderr
    assert demo_header == est.read_text().splitlines()[0] and "sfx_1" in demo_header.split(",")
    p = run(cli, "demo", cwd=tmp_path)  # default ./ctrforce-demo
    assert p.returncode == 0 and (tmp_path / "ctrforce-demo" / "estimates.csv").exists()


def test_a_scenario_pickles_and_writes_its_file(root):
    # Scenario travels pickled as its file (format_scenario_toml): what Python changed on it
    # comes back, and the file reads back to the same path and loads.
    import pickle

    import ctrforce

    sc = ctrforce.load_scenario(str(root / "scenarios" / "tracking_turning_6dof_noisy.toml"))
    sc.samples, sc.noise_seed = 33, 5
    back = pickle.loads(pickle.dumps(sc))
    assert (back.samples, back.noise_seed, back.orientations) == (33, 5, True)
    assert ctrforce.format_scenario_toml(back) == ctrforce.format_scenario_toml(sc)
    assert np.array_equal([q.q for q in back.path()], [q.q for q in sc.path()])
    text = ctrforce.format_scenario_toml(sc, "written by a test")
    assert text.startswith("# written by a test\n")
    again = ctrforce.parse_scenario_toml(text, "again")
    assert again.name == sc.name and again.noise_rms_3d == sc.noise_rms_3d
    robot = ctrforce.load_robot(str(root / "robots" / "paper_table2.toml"))
    sc.samples = 3
    a, b = ctrforce.simulate(robot, sc), ctrforce.simulate(robot, pickle.loads(pickle.dumps(sc)))
    assert np.array_equal(a[-1].measured, b[-1].measured) and np.array_equal(a[-1].true_force, b[-1].true_force)
