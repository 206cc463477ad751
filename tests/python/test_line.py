"""Line loads from Python and the command line (``Estimator.line_load``, ``ctrforce estimate
--forces line[:K]``): the resultant, centroid and profile in the Estimate, the Trajectory, the
estimates CSV and ``--load-out``; the errors for what a line load cannot do."""

from __future__ import annotations

import pickle
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ctrforce
from ctrforce import tracking
from test_tracking import simulated

ROBOT_FILE = Path(__file__).resolve().parents[2] / "robots" / "paper_table2.toml"
K = ctrforce._core._parse_force_locations("line", "--forces")[2]  # the default basis


@pytest.fixture(scope="module")
def line_load():
    return simulated("tracking_line_load", 120)


def test_run_finds_the_resultant_and_centroid_and_equals_the_loop(line_load):
    robot, scenario, samples = line_load
    sensors = list(scenario.sensors)
    tr = ctrforce.Estimator.line_load(robot, K, sensors).run(ctrforce.simulated_tracker_log(samples))
    est = ctrforce.Estimator.line_load(robot, K, sensors)
    one = [est.update(s.t, s.q, s.measured) for s in samples]
    assert tr.forces.shape == (len(samples), K, 3)  # the coefficients
    assert tr.load_s.shape == (len(samples), K) and tr.load_profile.shape == (len(samples), K, 3)
    assert np.array_equal(tr.centroid, [e.line.centroid for e in one])
    assert np.array_equal(tr.centroid_std, [e.line.centroid_std for e in one])
    assert np.allclose(tr.resultant_force[-1], one[-1].line.resultant, rtol=0, atol=1e-15)
    assert np.allclose(tr.resultant_force_std[-1], one[-1].line.resultant_std, rtol=1e-12, atol=1e-15)
    half = slice(len(samples) // 2, None)
    truth = np.array([s.true_force for s in samples])
    err = np.linalg.norm(tr.resultant_force[half] - truth[half], axis=1) / np.linalg.norm(truth[half], axis=1)
    middle = np.array([0.55 * s.q.beta[0] for s in samples])
    assert np.median(err) < 0.25
    assert np.median(np.abs(tr.centroid[half] - middle[half])) < 10e-3
    # the profile integrates to the resultant (hats: trapezoidal rule on the nodes)
    e = one[-1].line
    assert np.allclose(np.trapezoid(e.profile, e.node_s, axis=0), e.resultant, rtol=1e-9, atol=1e-12)
    assert (
        one[-1].line is not None
        and ctrforce.Estimator(robot, [1.0], sensors).update(samples[0].t, samples[0].q, samples[0].measured).line
        is None
    )


def test_a_line_trajectory_pickles(line_load):
    robot, scenario, samples = line_load
    tr = ctrforce.Estimator.line_load(robot, 3, list(scenario.sensors)).run(ctrforce.simulated_tracker_log(samples[:8]))
    back = pickle.loads(pickle.dumps(tr))
    for name in ("centroid", "centroid_std", "load_s", "load_profile"):
        assert np.array_equal(getattr(back, name), getattr(tr, name)), name
    fixed = ctrforce.Estimator(robot, [1.0], list(scenario.sensors)).run(ctrforce.simulated_tracker_log(samples[:3]))
    assert fixed.centroid.shape == (0,) and fixed.load_s.shape == (3, 0)


def test_a_wrong_basis_is_an_input_error(line_load):
    robot, scenario, _ = line_load
    for k in (0, 17):
        with pytest.raises(ctrforce.InputError, match="basis functions"):
            ctrforce.Estimator.line_load(robot, k, list(scenario.sensors))


def _estimate(cli, log, sensors, *extra):
    return subprocess.run(
        [cli, "estimate", "--robot", str(ROBOT_FILE), "--log", str(log), "--sensors", sensors, *extra],
        capture_output=True,
        text=True,
    )


def test_the_cli_writes_the_resultant_centroid_and_profile(line_load, tmp_path, cli):
    """ctrforce estimate --forces line:5 --load-out: the resultant and centroid columns, the
    profile in long form, and one-line errors."""
    robot, scenario, samples = line_load
    log = tmp_path / "log.csv"
    ctrforce.simulated_tracker_log(samples[:20]).write(str(log))
    sensors = ",".join(str(s) for s in scenario.sensors)
    out, loads = tmp_path / "est.csv", tmp_path / "loads.csv"
    r = _estimate(cli, log, sensors, "--forces", "line:5", "--out", str(out), "--load-out", str(loads))
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:9] == ["t", "Fx", "Fy", "Fz", "sFx", "sFy", "sFz", "s_c", "ss_c"] and "fx_1" not in header
    assert len(lines) == 21
    profile = np.loadtxt(loads, delimiter=",", skiprows=1)
    assert loads.read_text().splitlines()[0] == "t,s,wx,wy,wz" and profile.shape == (5 * 20, 5)
    last = profile[-5:]
    row = [float(v) for v in lines[-1].split(",")[:4]]
    assert np.allclose(np.trapezoid(last[:, 2:], last[:, 1], axis=0), row[1:4], rtol=1e-6, atol=1e-12)
    assert np.all(np.isfinite(profile))
    for extra, words in (
        (["--forces", "line:x"], "line or line:K"),
        (["--forces", "line:40"], "1..16"),
        (["--load-out", str(tmp_path / "x.csv")], "--load-out needs a line load"),
    ):
        r = _estimate(cli, log, sensors, *extra)
        assert r.returncode != 0 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_tracking_scores_the_centroid(line_load):
    robot, scenario, samples = line_load
    r = tracking.run(robot, scenario, "iekf", samples=samples, line=K)
    assert 0 <= r["location_error_mm"] < 10 and 0 <= r["location_coverage"] <= 1
    assert r["force_error_pct"] < 25


def test_a_patch_finds_the_stretch_from_python_and_the_cli(line_load, tmp_path, cli):
    """Estimator.patch_load / ctrforce estimate --forces patch: the resultant, centroid and
    extent of a uniform load on [0.35, 0.75] of the length (issue 27's line-load targets: 10 %,
    10 mm)."""
    robot, scenario, samples = line_load
    tr = ctrforce.Estimator.patch_load(robot, list(scenario.sensors)).run(ctrforce.simulated_tracker_log(samples))
    half = slice(len(samples) // 2, None)
    truth = np.array([s.true_force for s in samples])
    err = np.linalg.norm(tr.resultant_force[half] - truth[half], axis=1) / np.linalg.norm(truth[half], axis=1)
    L = np.array([s.q.beta[0] for s in samples])
    assert np.median(err) < 0.10
    assert np.median(np.abs(tr.centroid[half] - 0.55 * L[half])) < 10e-3
    extent = tr.load_s[half, 1] - tr.load_s[half, 0]
    assert np.median(np.abs(extent - 0.4 * L[half])) < 20e-3
    log = tmp_path / "log.csv"
    ctrforce.simulated_tracker_log(samples[:10]).write(str(log))
    out, loads = tmp_path / "est.csv", tmp_path / "loads.csv"
    r = _estimate(
        cli, log, ",".join(map(str, scenario.sensors)), "--forces", "patch", "--out", str(out), "--load-out", str(loads)
    )
    assert r.returncode == 0, r.stderr
    assert out.read_text().splitlines()[0].startswith("t,Fx,Fy,Fz,sFx,sFy,sFz,s_c,ss_c,")
    assert len(loads.read_text().splitlines()) == 1 + 2 * 10  # the patch's two ends per sample
    o = ctrforce.ObserverOptions()
    o.set_choice("method", "kpcs")
    with pytest.raises(ctrforce.InputError, match="patch"):
        ctrforce.Estimator.patch_load(robot, list(scenario.sensors), o)
