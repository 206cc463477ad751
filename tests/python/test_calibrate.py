"""Calibration (ctrforce.calibrate, `ctrforce calibrate | sweep`) and the tracker front end:
a perturbed truth recovered from a simulated sweep, the unobservable case reported, known loads
making absolute stiffness identifiable, bad inputs, and the CLI from sweep to estimate."""

import csv
import json
import math
import subprocess

import numpy as np
import pytest

import ctrforce
from ctrforce import sweep
from ctrforce.calibration import modified_robot

NOISE = 0.3e-3  # m per coordinate
NOISE_3D = NOISE * math.sqrt(3.0)  # the same, as the 3-D RMS per sensor
ROTATION = (5.0, np.array([3.0, -2.0, 1.0]) / math.sqrt(14.0))  # deg, axis
TRANSLATION_MM = np.array([20.0, -8.0, 12.0])  # mm, |t| = 24.7 mm
OFFSET_M = np.array([0.0, 1.0e-3, 2.828e-3])  # 3 mm, mostly along the tangent


def rotation(deg, axis):
    h = math.radians(deg) / 2
    q = np.concatenate([[math.cos(h)], math.sin(h) * axis])
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def perturbed_truth(nominal):
    """Precurvature +10 / -10 %, tube 2 stiffness +10 %, Poisson ratio +10 %."""
    t = nominal.tubes
    E = [t[0].youngs_modulus, 1.10 * t[1].youngs_modulus]
    nu = [ti.youngs_modulus / (2 * ti.shear_modulus) - 1 for ti in t]
    G = [E[i] / (2 * (1 + 1.10 * nu[i])) for i in range(2)]
    k = [1.10 * t[0].precurvature, 0.90 * t[1].precurvature]
    return modified_robot(nominal, precurvature=k, youngs_modulus=E, shear_modulus=G, name="perturbed truth")


def truth_frame():
    """Base from tracker: rotated 5 deg, shifted 25 mm, positions in mm, the coil 3 mm off the backbone."""
    return ctrforce.TrackerFrame(rotation(*ROTATION), TRANSLATION_MM, "mm", OFFSET_M[None, :])


@pytest.fixture(scope="module")
def nominal(table1_path):
    return ctrforce.load_robot(table1_path)


@pytest.fixture(scope="module")
def sweep_log(tmp_path_factory, nominal):
    q = sweep.configurations(nominal, 200, seed=3)
    path = tmp_path_factory.mktemp("cal") / "sweep.csv"
    path.write_text(sweep.simulate(perturbed_truth(nominal), q, tracker=truth_frame(), noise_rms_3d=NOISE_3D, seed=4))
    return path


@pytest.fixture(scope="module")
def fitted(nominal, sweep_log):
    return ctrforce.calibrate(nominal, [sweep_log], units="mm", holdout=0.25, seed=1)


def test_recovers_every_identifiable_parameter_of_a_perturbed_truth(fitted, nominal):
    truth = perturbed_truth(nominal)
    expect = {
        "precurvature_1": truth.tubes[0].precurvature,
        "precurvature_2": truth.tubes[1].precurvature,
        "stiffness_2": 1.10,
        "torsion": truth.tubes[0].shear_modulus / nominal.tubes[0].shear_modulus,
    }
    assert set(expect) <= set(fitted.names)
    for name, want in expect.items():
        v, se = fitted.parameter(name)
        assert abs(v - want) <= 3 * se, (name, v, want, se)
        if name == "stiffness_2":
            # From 150 tip positions at 0.3 mm the stiffness ratio's standard error is 2.5-2.7 %: 2 % is
            # inside its noise (over 6 noise seeds x 2 splits it missed 2 % 6 times, never 1.3 SE). What
            # must hold is the error bar itself: honest (3 SE above) and as small as the data allow.
            assert se < 0.03 * want, (name, se)
        else:
            assert abs(v - want) <= 0.02 * abs(want), (name, v, want)
    # Registration: the fitted base-from-tracker rotation against the truth's, within 3 SE and 2 %
    # of the 5 deg; translation and sensor offset within 0.5 mm (and 3 SE).
    R_true = np.asarray(truth_frame().rotation)
    R_fit = np.asarray(fitted.tracker.rotation)
    angle = math.acos(np.clip((np.trace(R_fit.T @ R_true) - 1) / 2, -1, 1))
    se_rot = max(fitted.parameter(f"rotation_{a}")[1] for a in "xyz")
    assert angle <= 3 * math.sqrt(3) * se_rot and math.degrees(angle) <= 0.02 * ROTATION[0], angle
    t_true = np.asarray(truth_frame().translation)
    for c, a in enumerate("xyz"):
        v, se = fitted.parameter(f"translation_{a}")
        assert abs(v - t_true[c]) <= max(3 * se, 1e-9) and abs(v - t_true[c]) <= 0.5, (a, v, t_true[c], se)
        o, se_o = fitted.parameter(f"sensor_offset_1_{a}")
        assert abs(o - OFFSET_M[c]) <= 3 * se_o and abs(o - OFFSET_M[c]) <= 0.5e-3, (a, o, OFFSET_M[c], se_o)
    # The hold-out tip error is the noise: a 3-D distance of N(0, 0.3 mm) per coordinate has mean
    # 0.3 mm * sqrt(8 / pi) = 0.48 mm; within 1.5x of that, and far below the start's.
    noise_mm = 1e3 * NOISE * math.sqrt(8 / math.pi)
    assert fitted.holdout["after"]["mean_mm"] <= 1.5 * noise_mm
    assert fitted.holdout["before"]["mean_mm"] > 3 * fitted.holdout["after"]["mean_mm"]
    assert fitted.holdout["after"]["count"] == 50 and fitted.configurations == 150
    assert 0.8 * 1e3 * NOISE < fitted.noise_rms_mm < 1.2 * 1e3 * NOISE
    # The axial sensor offset and the registration's z shift are nearly one combination.
    assert any({a, b} == {"translation_z", "sensor_offset_1_z"} for a, b, _ in fitted.correlated)
    cov = fitted.covariance
    assert cov.shape == (len(fitted.names),) * 2 and np.allclose(cov, cov.T)


def test_the_calibrated_robot_and_frame_reproduce_the_truths_shapes(fitted, nominal):
    truth = perturbed_truth(nominal)
    q = sweep.configurations(nominal, 20, seed=99)
    true_log = np.array(list(csv.DictReader(sweep.simulate(truth, q, tracker=truth_frame()).splitlines())))
    fit_log = list(csv.DictReader(sweep.simulate(fitted.robot, q, tracker=fitted.tracker).splitlines()))
    d = [
        math.dist([float(a[f"true_{c}_1"]) for c in "xyz"], [float(b[f"true_{c}_1"]) for c in "xyz"])
        for a, b in zip(true_log, fit_log)
    ]
    assert max(d) < 0.5  # mm, noise-free: the calibrated model is the truth to a fraction of the noise


def test_absolute_stiffness_from_unloaded_logs_is_reported_not_fitted(nominal, sweep_log):
    lines = []
    r = ctrforce.calibrate(
        nominal, [sweep_log], units="mm", fit=["stiffness_1", "stiffness_2", "registration"], progress=lines.append
    )
    assert "stiffness_1" not in r.names and "stiffness_2" in r.names
    assert [n for n, _ in r.unobservable] == ["stiffness_1"]
    assert "unobservable from unloaded logs" in r.unobservable[0][1]
    assert any(line.startswith("not fitted: stiffness_1") for line in lines)
    assert r.to_json()["unobservable"][0]["parameter"] == "stiffness_1"


def test_a_known_load_makes_absolute_stiffness_identifiable(tmp_path, nominal):
    truth = perturbed_truth(nominal)
    E = [1.08 * t.youngs_modulus for t in truth.tubes]
    G = [1.08 * t.shear_modulus for t in truth.tubes]
    stiffer = modified_robot(truth, youngs_modulus=E, shear_modulus=G, name="stiffer truth")
    q = sweep.configurations(nominal, 40, seed=5)
    free = tmp_path / "free.csv"
    loaded = tmp_path / "loaded.csv"
    free.write_text(sweep.simulate(stiffer, q, noise_rms_3d=NOISE_3D, seed=6))
    loaded.write_text(sweep.simulate(stiffer, q, noise_rms_3d=NOISE_3D, seed=7, tip_force=[0.0, -0.05, 0.0]))
    r = ctrforce.calibrate(nominal, [free, loaded], fit=["precurvature", "stiffness", "torsion"])
    assert r.unobservable == []
    for name, want in (("stiffness_1", 1.08), ("stiffness_2", 1.08 * 1.10)):
        v, se = r.parameter(name)
        assert abs(v - want) <= 3 * se and abs(v - want) <= 0.02 * want, (name, v, want, se)


def test_bad_inputs_are_clear_errors(tmp_path, nominal, sweep_log):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1\n0,0,0,0.1,0.05,0,0\n")
    with pytest.raises(ctrforce.CalibrationError, match=r"bad.csv:1: missing column 'z_1'"):
        ctrforce.calibrate(nominal, [bad])
    empty = tmp_path / "empty.csv"
    empty.write_text("t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1\n")
    with pytest.raises(ctrforce.CalibrationError, match=r"empty.csv: no configurations"):
        ctrforce.calibrate(nominal, [empty])
    text = bad.read_text().replace("x_1,y_1", "x_1,y_1,z_1").replace("0,0\n", "0,0,abc\n")
    bad.write_text(text)
    with pytest.raises(ctrforce.CalibrationError, match=r"bad.csv:2: column 'z_1': 'abc' is not a number"):
        ctrforce.calibrate(nominal, [bad])
    with pytest.raises(ctrforce.CalibrationError, match=r"--bound precurvature_1 = 8.0:9.0 excludes the start 6.46"):
        ctrforce.calibrate(nominal, [sweep_log], units="mm", bounds={"precurvature_1": (8.0, 9.0)})
    with pytest.raises(ctrforce.CalibrationError, match=r"unknown key 'curvature'"):
        ctrforce.calibrate(nominal, [sweep_log], fit=["curvature"])
    with pytest.raises(ctrforce.CalibrationError, match=r"no logs"):
        ctrforce.calibrate(nominal, [])


def run(cli, *args, **kw):
    return subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=600, **kw)


def test_cli_sweep_calibrate_then_estimate_in_the_trackers_frame(cli, tmp_path, table1_path, nominal):
    truth = tmp_path / "truth.toml"
    truth.write_text(ctrforce.format_robot_toml(perturbed_truth(nominal)))
    frame = tmp_path / "truth_tracker.toml"
    frame.write_text(ctrforce.format_tracker_toml(truth_frame(), "the true tracker frame"))
    plan = run(cli, "sweep", "--robot", table1_path, "--count", "5", "--out", tmp_path / "plan.csv")
    assert plan.returncode == 0, plan.stderr
    assert (tmp_path / "plan.csv").read_text().startswith("t,alpha_1,alpha_2,beta_1,beta_2\n")
    sw = run(
        cli,
        "sweep",
        "--robot",
        table1_path,
        "--count",
        "120",
        "--seed",
        "11",
        "--simulate",
        "--truth-robot",
        truth,
        "--tracker",
        frame,
        "--noise-rms-3d",
        NOISE_3D,
        "--out",
        tmp_path / "sweep.csv",
    )
    assert sw.returncode == 0, sw.stderr
    cal = run(
        cli,
        "calibrate",
        "--robot",
        table1_path,
        "--log",
        tmp_path / "sweep.csv",
        "--units",
        "mm",
        "--holdout",
        "0.25",
        "--out",
        tmp_path / "cal.toml",
        "--registration-out",
        tmp_path / "reg.toml",
        "--report",
        tmp_path / "rep.json",
    )
    assert cal.returncode == 0, cal.stderr
    assert "iteration 1:" in cal.stderr and "holdout tip error (mm)" in cal.stderr
    rep = json.loads((tmp_path / "rep.json").read_text())
    for part in ("train", "holdout"):
        for when in ("before", "after"):
            assert set(rep[part][when]) >= {"mean_mm", "median_mm", "p90_mm", "max_mm"}
    assert rep["holdout"]["after"]["mean_mm"] < 1.5 * 1e3 * NOISE * math.sqrt(8 / math.pi)
    calibrated = ctrforce.load_robot(str(tmp_path / "cal.toml"))  # the files load as they are
    reg = ctrforce.load_tracker(str(tmp_path / "reg.toml"))
    assert (tmp_path / "cal.toml").read_text().startswith("# calibrated by ctrforce calibrate")
    assert reg.units == "mm" and calibrated.tube_count == 2
    # A loaded log in the tracker's frame and units: estimate with the calibrated robot + tracker file.
    force = np.array([0.0, -0.03, 0.0])
    q = np.tile([0.4, 1.0, 0.15, 0.05], (40, 1)) + np.linspace(0, 1, 40)[:, None] * [0.3, 0.0, 0.0, 0.0]
    log = tmp_path / "loaded.csv"
    log.write_text(
        sweep.simulate(perturbed_truth(nominal), q, tracker=truth_frame(), noise_rms_3d=0.0, tip_force=force)
    )
    est = run(
        cli,
        "estimate",
        "--robot",
        tmp_path / "cal.toml",
        "--tracker",
        tmp_path / "reg.toml",
        "--log",
        log,
        "--out",
        tmp_path / "est.csv",
    )
    assert est.returncode == 0, est.stderr
    rows = list(csv.DictReader((tmp_path / "est.csv").read_text().splitlines()))
    assert len(rows) == 40
    f = np.array([[float(r[f"f{c}_1"]) for c in "xyz"] for r in rows[-10:]]).mean(axis=0)
    assert np.linalg.norm(f - force) < 0.15 * np.linalg.norm(force), f
    # Nominal robot, no front end: the same log is 25 mm off and the estimate is far from the force.
    raw = run(cli, "estimate", "--robot", table1_path, "--log", log, "--out", tmp_path / "raw.csv")
    assert raw.returncode == 0, raw.stderr
    rows = list(csv.DictReader((tmp_path / "raw.csv").read_text().splitlines()))
    f_raw = np.array([float(rows[-1][f"f{c}_1"]) for c in "xyz"])
    assert np.linalg.norm(f_raw - force) > 3 * np.linalg.norm(f - force)


def test_estimate_through_a_front_end_equals_estimate_in_the_base_frame(cli, tmp_path, table1_path, nominal):
    q = np.tile([0.2, 0.9, 0.14, 0.05], (25, 1)) + np.linspace(0, 1, 25)[:, None] * [0.2, -0.1, 0.004, 0.0]
    frame = ctrforce.TrackerFrame(
        rotation(30.0, np.array([0.0, 0.6, 0.8])),
        np.array([5.0, 7.0, -40.0]),
        "mm",
        alpha_offset_rad=np.array([0.05, -0.02]),
        beta_offset_m=np.array([0.001, 0.0]),
    )
    (tmp_path / "frame.toml").write_text(ctrforce.format_tracker_toml(frame))
    base = sweep.simulate(nominal, q, noise_rms_3d=2e-4 * 3**0.5, seed=2, tip_force=[0.02, 0.0, 0.0])
    (tmp_path / "base.csv").write_text(base)
    # The same log as the tracker and the encoders would have written it.
    rows = list(csv.DictReader(base.splitlines()))
    fields = list(rows[0].keys())
    for r in rows:
        p = np.array([[float(r[f"{c}_1"]) for c in "xyz"]])
        r.update(zip(("x_1", "y_1", "z_1"), map(repr, np.asarray(frame.positions_to_log(p))[0].tolist())))
        a = ctrforce.Actuation(
            np.array([float(r["alpha_1"]), float(r["alpha_2"])]), np.array([float(r["beta_1"]), float(r["beta_2"])])
        )
        enc = frame.actuation_to_log(a)
        for i in range(2):
            r[f"alpha_{i + 1}"], r[f"beta_{i + 1}"] = repr(float(enc.alpha[i])), repr(float(enc.beta[i]))
    with open(tmp_path / "tracker.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    a = run(cli, "estimate", "--robot", table1_path, "--log", tmp_path / "base.csv", "--out", tmp_path / "a.csv")
    b = run(
        cli,
        "estimate",
        "--robot",
        table1_path,
        "--log",
        tmp_path / "tracker.csv",
        "--tracker",
        tmp_path / "frame.toml",
        "--out",
        tmp_path / "b.csv",
    )
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    A = np.genfromtxt(tmp_path / "a.csv", delimiter=",", names=True)
    B = np.genfromtxt(tmp_path / "b.csv", delimiter=",", names=True)
    for name in ("fx_1", "fy_1", "fz_1", "tip_x", "tip_y", "tip_z"):
        assert np.allclose(A[name], B[name], rtol=1e-6, atol=1e-9), name


def test_estimate_rejects_a_tracker_file_that_does_not_fit(cli, tmp_path, table1_path, sweep_log):
    (tmp_path / "two.toml").write_text("[[sensor]]\noffset_m = [0, 0, 0]\n[[sensor]]\noffset_m = [0, 0, 0]\n")
    r = run(cli, "estimate", "--robot", table1_path, "--log", sweep_log, "--tracker", tmp_path / "two.toml")
    assert r.returncode == 1 and r.stderr.strip().count("\n") == 0
    assert "two.toml: 2 [[sensor]] offsets for 1 sensor(s)" in r.stderr
    (tmp_path / "cm.toml").write_text('units = "cm"\n')
    r = run(cli, "estimate", "--robot", table1_path, "--log", sweep_log, "--tracker", tmp_path / "cm.toml")
    assert r.returncode == 1 and 'cm.toml: units = \'cm\': expected "m" or "mm"' in r.stderr


def test_cli_calibrate_errors_are_one_line_and_non_zero(cli, tmp_path, table1_path, sweep_log):
    r = run(
        cli,
        "calibrate",
        "--robot",
        table1_path,
        "--log",
        sweep_log,
        "--units",
        "mm",
        "--out",
        tmp_path / "x.toml",
        "--bound",
        "torsion=2:3",
    )
    assert r.returncode == 1 and r.stderr.strip() == "error: --bound torsion = 2.0:3.0 excludes the start 1 x G"
    assert not (tmp_path / "x.toml").exists()
    r = run(cli, "calibrate", "--help")
    assert r.returncode == 0 and "--registration-out" in r.stdout
    r = run(cli, "calibrate", "--robot", table1_path, "--log", tmp_path / "missing.csv", "--out", tmp_path / "x.toml")
    assert r.returncode == 1 and "missing.csv: cannot open file (No such file or directory)" in r.stderr
    r = run(cli, "sweep", "--robot", table1_path, "--count", "0")
    assert r.returncode == 1 and "--count 0: need at least one configuration" in r.stderr


def test_tracker_frame_api(tmp_path):
    f = truth_frame()
    text = ctrforce.format_tracker_toml(f, "a header")
    g = ctrforce.parse_tracker_toml(text, "t.toml")
    assert np.allclose(g.rotation, f.rotation, atol=1e-15) and np.array_equal(g.sensor_offsets_m, f.sensor_offsets_m)
    assert g.units == "mm" and g.metres_per_unit == 1e-3
    with pytest.raises(ctrforce.InputError, match="registration rotation is not a rotation"):
        ctrforce.TrackerFrame(2 * np.eye(3))
    with pytest.raises(ctrforce.InputError, match=r"positions: expected an array of shape \(K, 3\)"):
        f.positions_to_base(np.zeros((2, 4)))
    assert 'TrackerFrame(units="mm"' in repr(f)


def test_pcs_sensor_offsets_turn_with_the_innermost_tube_as_in_cosserat(nominal):
    """The estimator's model (PCS) puts an offset tracked point where the exact model does:
    backbone point + the innermost tube's material frame (Cosserat tip_rotation) @ offset."""
    off = np.array([[1e-3, -2e-3, 3e-3]])
    opt = ctrforce.PcsOptions()
    opt.pieces_per_section = 100
    for alpha in ([0.3, 1.2], [-2.0, 0.4]):
        q = ctrforce.Actuation(np.array(alpha), np.array([0.15, 0.05]))
        exact = ctrforce.CosseratSolver(nominal).solve(q)
        want = np.asarray(exact.tip) + np.asarray(exact.tip_rotation) @ off[0]
        st, _ = ctrforce.PcsModel(nominal, [1.0], [1.0], opt, off).solve(q, np.zeros((1, 3)), np.zeros(2))
        plain, _ = ctrforce.PcsModel(nominal, [1.0], [1.0], opt).solve(q, np.zeros((1, 3)), np.zeros(2))
        assert np.linalg.norm(st.sensor_points[0] - want) < 2e-6
        assert np.linalg.norm(plain.sensor_points[0] - want) > 3e-3  # the offset is really there


def test_interior_sensor_points_and_frames_match_the_pcs_model(nominal):
    """The sensing model (tracked_points: Hermite positions, interpolated frames and twist off the
    Cosserat samples, the offset in the material frame) against the PCS model's exact corners."""
    off = np.array([[1.5e-3, 0.5e-3, -1e-3], [0.0, 0.0, 2e-3]])
    opt = ctrforce.PcsOptions()
    opt.pieces_per_section = 100
    q = ctrforce.Actuation(np.array([0.7, -1.1]), np.array([0.16, 0.055]))
    exact = ctrforce.CosseratSolver(nominal).solve(q)
    fractions = [0.37, 0.81]
    got, R = ctrforce.tracked_points(exact, q.beta[0], fractions, off)
    P, R0 = ctrforce.tracked_points(exact, q.beta[0], fractions)
    st, _ = ctrforce.PcsModel(nominal, [1.0], fractions, opt, off).solve(q, np.zeros((1, 3)), np.zeros(2))
    assert np.abs(got - np.asarray(st.sensor_points)).max() < 5e-6
    assert np.allclose(R, R0) and np.allclose(got, P + np.einsum("kij,kj->ki", R, off), atol=1e-15)
    tip, tip_frame = ctrforce.tracked_points(exact, q.beta[0], [1.0])
    assert np.array_equal(tip[0], exact.tip) and np.allclose(tip_frame[0], exact.tip_rotation, atol=1e-14)
    with pytest.raises(ctrforce.InputError, match=r"offsets: expected an array of shape \(2, 3\)"):
        ctrforce.tracked_points(exact, q.beta[0], fractions, off[:1])
    with pytest.raises(ctrforce.InputError, match=r"fraction 1.5 must be in \(0, 1\]"):
        ctrforce.tracked_points(exact, q.beta[0], [1.5])
    for k in range(2):  # as orthonormal as the integration keeps the solver's frames
        assert np.allclose(R[k].T @ R[k], np.eye(3), atol=1e-6)


def test_a_sweep_that_cannot_determine_the_parameters_says_so(cli, tmp_path, table1_path, sweep_log):
    rows = sweep_log.read_text().splitlines()
    (tmp_path / "same.csv").write_text("\n".join([rows[0]] + [rows[2]] * 20) + "\n")  # one configuration, 20 times
    r = run(
        cli,
        "calibrate",
        "--robot",
        table1_path,
        "--log",
        tmp_path / "same.csv",
        "--units",
        "mm",
        "--quiet",
        "--fit",
        "registration,sensor_offset",
        "--out",
        tmp_path / "x.toml",
        "--report",
        tmp_path / "r.json",
    )
    assert r.returncode == 0, r.stderr
    assert "unidentifiable combination" in r.stderr and "warning: these logs do not determine" in r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())  # strict JSON: an undetermined error is null
    assert rep["weak_combinations"] and any(p["standard_error"] is None for p in rep["parameters"].values())


def test_the_shipped_calibration_example_is_the_tests_truth(root, nominal):
    """The calibration tutorial (docs/tutorials/calibration.md) uses robots/calibration_example/: the same truth as here."""
    robot = ctrforce.load_robot(str(root / "robots" / "calibration_example" / "truth_robot.toml"))
    frame = ctrforce.load_tracker(str(root / "robots" / "calibration_example" / "truth_tracker.toml"))
    truth = perturbed_truth(nominal)
    for a, b in zip(robot.tubes, truth.tubes):
        assert (a.precurvature, a.youngs_modulus, a.shear_modulus) == (
            b.precurvature,
            b.youngs_modulus,
            b.shear_modulus,
        )
    want = truth_frame()
    assert np.allclose(frame.rotation, want.rotation, atol=1e-15) and np.array_equal(
        frame.translation, want.translation
    )
    assert np.array_equal(frame.sensor_offsets_m, want.sensor_offsets_m) and frame.units == "mm"


def test_cli_sweep_grid_ranges_and_calibrate_two_coils_on_a_holdout_log(cli, tmp_path, table1_path, nominal):
    """sweep --grid/--alpha-range/--beta-range/--dt writes the grid it says; calibrate fits two coils
    from a start tracker file (its units), scores a separate hold-out log and stops at its limit."""
    plan = tmp_path / "plan.csv"
    r = run(
        cli,
        "sweep",
        "--robot",
        table1_path,
        "--grid",
        "--count",
        "16",
        "--alpha-range=-1:1",  # a negative value after an option needs the = form (argparse)
        "--beta-range",
        "0.1:0.14,0.04:0.06",
        "--dt",
        "0.5",
        "--out",
        plan,
    )
    assert r.returncode == 0, r.stderr
    q = np.loadtxt(plan, delimiter=",", skiprows=1)
    assert q.shape == (16, 5)  # 2 values per actuator, every one ordered (beta_1 >= 0.1 > 0.06 >= beta_2)
    np.testing.assert_allclose(q[:, 0], 0.5 * np.arange(16))
    for c, values in ((1, [-1, 1]), (2, [-1, 1]), (3, [0.1, 0.14]), (4, [0.04, 0.06])):
        assert sorted(set(q[:, c].tolist())) == values, c
    truth = tmp_path / "truth.toml"
    truth.write_text(ctrforce.format_robot_toml(perturbed_truth(nominal)))
    frame = tmp_path / "truth_frame.toml"
    frame.write_text(ctrforce.format_tracker_toml(ctrforce.TrackerFrame(np.eye(3), [4.0, -3.0, 2.0], "mm")))
    start = tmp_path / "start.toml"
    start.write_text('units = "mm"\n')
    logs = {}
    truth_args = ["--truth-robot", truth, "--tracker", frame, "--sensors", "0.5,1", "--noise-rms-3d", NOISE_3D]
    for name, count, seed in (("fit", 40, 1), ("holdout", 20, 2)):
        logs[name] = tmp_path / f"{name}.csv"
        r = run(cli, "sweep", "--robot", table1_path, "--count", count, "--seed", seed, "--simulate", *truth_args)
        assert r.returncode == 0, r.stderr
        logs[name].write_text(r.stdout)
    assert "x_2" in logs["fit"].read_text().splitlines()[0]
    fit = ["--log", logs["fit"], "--holdout-log", logs["holdout"], "--tracker", start, "--sensors", "0.5,1"]
    fit += ["--fit", "precurvature,registration", "--max-iterations", "3", "--quiet"]
    out = ["--out", tmp_path / "cal.toml", "--registration-out", tmp_path / "reg.toml"]
    out += ["--report", tmp_path / "rep.json"]
    cal = run(cli, "calibrate", "--robot", table1_path, *fit, *out)
    assert cal.returncode == 0, cal.stderr
    assert "iteration 1:" not in cal.stderr  # --quiet
    rep = json.loads((tmp_path / "rep.json").read_text())
    assert rep["train"]["after"]["count"] == 40 and rep["holdout"]["after"]["count"] == 20
    assert 1 <= rep["iterations"] <= 3  # one Jacobian per iteration, within the evaluation limit
    assert ctrforce.load_tracker(str(tmp_path / "reg.toml")).units == "mm"  # the start file's units
    # two coils per configuration and the right parameters: the hold-out log is fitted too
    assert rep["holdout"]["after"]["mean_mm"] < 0.5 * rep["holdout"]["before"]["mean_mm"], rep["holdout"]
    for k in (1, 2):
        value = rep["parameters"][f"precurvature_{k}"]["value"]
        assert value == pytest.approx(perturbed_truth(nominal).tubes[k - 1].precurvature, rel=0.03), k


def test_default_sweep_limits_exercise_the_curved_parts(nominal):
    """The documented defaults (ctrforce.sweep): alpha in [-pi, pi]; the outer tube out by half to
    all of its curved length, the inner one beyond it by half to all of its own."""
    alpha, beta = sweep.default_limits(nominal)
    np.testing.assert_allclose(alpha, [[-math.pi, math.pi]] * 2)
    inner, outer = nominal.tubes
    np.testing.assert_allclose(beta[1], [0.5 * outer.curved_length, outer.curved_length])
    lo = 0.5 * outer.curved_length + 0.5 * inner.curved_length
    np.testing.assert_allclose(beta[0], [lo, min(inner.length, outer.curved_length + inner.curved_length)])
    q = sweep.configurations(nominal, 50, seed=5)
    assert np.all((q[:, 2:] >= beta[:, 0]) & (q[:, 2:] <= beta[:, 1])) and np.all(q[:, 2] >= q[:, 3])


def test_cli_sweep_with_a_known_tip_load_writes_it_and_the_loaded_shapes(cli, table1_path, nominal):
    r = run(
        cli, "sweep", "--robot", table1_path, "--count", "3", "--simulate", "--sensors", "1", "--tip-force", "0,-0.05,0"
    )
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(r.stdout.splitlines()))
    assert len(rows) == 3
    for row in rows:
        assert [float(row[f"load_f{c}"]) for c in "xyz"] == [0.0, -0.05, 0.0]
        q = ctrforce.Actuation([float(row[f"alpha_{i}"]) for i in (1, 2)], [float(row[f"beta_{i}"]) for i in (1, 2)])
        tip = ctrforce.shape(nominal, q, ctrforce.Loads.tip(np.array([0.0, -0.05, 0.0]), q.beta[0])).tip
        np.testing.assert_allclose([float(row[f"true_{c}_1"]) for c in "xyz"], tip, atol=1e-6)
    r = run(cli, "sweep", "--robot", table1_path, "--count", "3", "--simulate", "--tip-force", "0,1")
    assert r.returncode == 1 and "--tip-force (fx,fy,fz N): expected 3 values, got 2" in r.stderr


def test_calibration_problem_jacobian_matches_finite_differences(nominal, sweep_log):
    # CalibrationProblem: every Jacobian column against central differences of its residual (the
    # registration and offset columns are analytic, the mechanical one a forward difference of
    # warm-started solves), and the fit's rotation bounds centred on the Kabsch start.
    from ctrforce import calibration as cal

    n, ns = nominal.tube_count, 1
    frame = ctrforce.TrackerFrame(units="mm")
    names, _ = cal._parse_fit(["precurvature_1", "registration", "sensor_offset"], n, ns, False)
    params = cal._make_parameters(nominal, names, frame, ns, None)
    data = cal.Configurations.of([cal.read_log(sweep_log, n, ns)], n, ns).rows(np.arange(8))
    problem = cal.CalibrationProblem(nominal, params, frame, [1.0], data)
    problem.start_registration()
    x = problem.start()
    lower, upper = problem.bounds()
    rot = [i for i, p in enumerate(params) if p.kind == "registration" and p.index < 3]
    assert np.allclose(upper[rot] - x[rot], math.pi) and np.allclose(x[rot] - lower[rot], math.pi)
    assert np.any(np.abs(x[rot]) > 0.01)  # the start is Kabsch's, not zero
    problem.fitting = False
    J = problem.jacobian(x)
    assert J.shape == (problem.residual_count, len(params)) == (24, len(params))
    for c, p in enumerate(params):
        h = 1e-4 * p.scale
        e = np.zeros_like(x)
        e[c] = h
        fd = (problem.residual(x + e) - problem.residual(x - e)) / (2 * h)
        tol = 2e-2 if p.mechanical else 1e-6
        assert np.linalg.norm(J[:, c] - fd) <= tol * np.linalg.norm(fd) + 1e-12, p.name
    u = problem.uncertainty(x)
    assert u.covariance.shape == (len(params), len(params)) and np.all(u.standard_errors > 0)
