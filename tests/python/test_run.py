"""The one estimator driver from Python (estimator/trajectory.hpp): Estimator.run over a
TrackerLog, equal to the per-sample loop, with the warnings, kept shapes and errors of
``ctrforce estimate``."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

import ctrforce
from test_tracking import simulated


@pytest.fixture(scope="module")
def three_sensor_run():
    robot, scenario, samples = simulated("tracking_moving_distributed_3", 40)
    return robot, scenario, samples


def test_run_is_the_update_loop(three_sensor_run):
    robot, scenario, samples = three_sensor_run
    sensors = list(scenario.sensors)
    tr = ctrforce.Estimator(robot, [0.5, 1.0], sensors).run(ctrforce.simulated_tracker_log(samples), shapes=3)
    est = ctrforce.Estimator(robot, [0.5, 1.0], sensors)
    one = [est.update(s.t, s.q, s.measured) for s in samples]
    assert len(tr) == tr.samples == len(samples) and tr.error_bars
    assert np.array_equal(tr.t, [e.t for e in one])
    assert np.array_equal(tr.forces, np.array([e.forces for e in one]))
    assert np.array_equal(tr.force_std, np.array([e.force_std for e in one]))
    assert np.array_equal(tr.resultant_force, np.array([e.forces.sum(axis=0) for e in one]))
    assert np.array_equal(tr.resultant_force_std, np.array([e.resultant_force_std for e in one]))
    assert np.array_equal(tr.tip, np.array([e.tip for e in one]))
    assert np.array_equal(tr.sensors, np.array([e.sensors for e in one]))
    assert np.array_equal(tr.position_noise, np.array([e.position_noise for e in one]))
    assert np.array_equal(tr.omega_F, [e.omega_F for e in one])
    assert [str(s) for s in tr.status] == [str(e.status) for e in one]
    assert tr.shape_rows == [37, 38, 39] and len(tr.shapes) == 3
    assert np.array_equal(tr.shapes[-1].positions, est.shape().positions)  # the last sample's backbone
    assert np.all(tr.update_seconds > 0) and tr.warnings == []


def test_kpcs_run_has_no_error_bars(three_sensor_run):
    robot, scenario, samples = three_sensor_run
    opt = ctrforce.ObserverOptions()
    opt.set_choice("method", "kpcs")
    tr = ctrforce.Estimator(robot, [1.0], list(scenario.sensors), opt).run(ctrforce.simulated_tracker_log(samples))
    assert not tr.error_bars and np.all(tr.force_std == 0) and tr.position_noise.shape == (len(samples), 0)
    assert tr.shapes == [] and tr.shape_rows == []


def test_run_of_a_file_warns_with_lines_and_applies_the_tracker(three_sensor_run, tmp_path):
    robot, scenario, samples = three_sensor_run
    log = ctrforce.simulated_tracker_log(samples[:20])
    positions = log.positions.copy()
    positions[9, 1] += [2.0, 0.0, 0.0]  # sensor 2 at row 10: 2 m off, jumped there and back
    path = tmp_path / "log.csv"
    ctrforce.TrackerLog(log.t, log.q, positions).write(str(path))
    est = ctrforce.Estimator(robot, [1.0], list(scenario.sensors))
    tr = est.run(ctrforce.TrackerLog.read(str(path)))
    assert [(w.sample, w.line) for w in tr.warnings] == [(10, 11), (10, 11), (11, 12)]
    assert all(w.message.startswith("sensor 2 ") for w in tr.warnings)
    # The same log in mm, through a tracker frame: the same estimates.
    frame = ctrforce.TrackerFrame(units="mm")
    mm = ctrforce.TrackerLog(log.t, log.q, 1e3 * log.positions)
    a = ctrforce.Estimator(robot, [1.0], list(scenario.sensors)).run(mm, tracker=frame)
    b = ctrforce.Estimator(robot, [1.0], list(scenario.sensors)).run(log)
    assert np.allclose(a.forces, b.forces, rtol=1e-6, atol=1e-9)
    with pytest.raises(ctrforce.InputError, match="warn_distance and warn_jump must be >= 0"):
        est.run(log, warn_distance=-1.0)


def test_estimate_cli_writes_what_run_returns(cli, three_sensor_run, tmp_path, table2_path):
    # `ctrforce estimate` and Estimator.run are one driver: the CSV's forces are the run's, to
    # the CSV's 12 digits.
    robot, scenario, samples = three_sensor_run
    log = ctrforce.simulated_tracker_log(samples)
    path = tmp_path / "log.csv"
    log.write(str(path))
    sensors = ",".join(f"{f:g}" for f in scenario.sensors)
    p = subprocess.run(
        [cli, "estimate", "--robot", table2_path, "--log", str(path), "--sensors", sensors],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    header = lines[0].split(",")
    rows = np.array([[float(v) for v in r.split(",")[: header.index("status")]] for r in lines[1:]])
    tr = ctrforce.Estimator(robot, [1.0], list(scenario.sensors)).run(ctrforce.TrackerLog.read(str(path)))
    for c, name in enumerate(("fx_1", "fy_1", "fz_1")):
        assert np.allclose(rows[:, header.index(name)], tr.forces[:, 0, c], rtol=1e-11, atol=1e-14)


def test_a_trajectory_pickles_with_its_shapes_and_warnings(three_sensor_run):
    import pickle

    robot, scenario, samples = three_sensor_run
    log = ctrforce.simulated_tracker_log(samples[:12])
    positions = log.positions.copy()
    positions[5, 0] += [2.0, 0.0, 0.0]
    tr = ctrforce.Estimator(robot, [1.0], list(scenario.sensors)).run(
        ctrforce.TrackerLog(log.t, log.q, positions), shapes=2
    )
    back = pickle.loads(pickle.dumps(tr))
    for name in ("t", "forces", "force_std", "resultant_force_std", "tip", "sensors", "position_noise", "omega_F"):
        assert np.array_equal(getattr(back, name), getattr(tr, name)), name
    assert [str(s) for s in back.status] == [str(s) for s in tr.status] and back.error_bars
    assert back.shape_rows == tr.shape_rows == [10, 11]
    assert np.array_equal(back.shapes[1].positions, tr.shapes[1].positions)
    assert [(w.sample, w.message) for w in back.warnings] == [(w.sample, w.message) for w in tr.warnings] != []
