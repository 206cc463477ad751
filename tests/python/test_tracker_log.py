"""The tracker log from Python: the C++ reader and writer as arrays (io/tracker_log.hpp)."""

import pickle

import numpy as np
import pytest

import ctrforce


def _log(rows=4, sensors=2):
    rng = np.random.default_rng(3)
    t = 0.1 * np.arange(rows)
    q = np.column_stack([rng.uniform(-1, 1, (rows, 2)), np.tile([0.19, 0.1], (rows, 1))])
    positions = rng.normal(0, 0.05, (rows, sensors, 3))
    positions[1, 0] = np.nan  # a dropout
    return t, q, positions


def test_made_written_and_read_back_to_the_same_doubles(tmp_path):
    t, q, positions = _log()
    loads = np.tile([0.0, -0.05, 0.01], (4, 1))
    extra = {"true_tip_x": np.linspace(0, 1, 4) / 3, "true_tip_y": np.ones(4)}
    log = ctrforce.TrackerLog(t, q, positions, loads=loads, extra=extra, source="made")
    assert (log.rows, log.tubes, log.sensors, len(log)) == (4, 2, 2, 4)
    path = tmp_path / "log.csv"
    log.write(str(path))
    head = path.read_text().splitlines()[0].split(",")
    assert head[:5] == ["t", "alpha_1", "alpha_2", "beta_1", "beta_2"]
    assert head[5:11] == ["x_1", "y_1", "z_1", "x_2", "y_2", "z_2"]
    assert head[11:] == ["load_fx", "load_fy", "load_fz", "true_tip_x", "true_tip_y"]  # the order given
    back = ctrforce.TrackerLog.read(str(path))
    assert np.array_equal(back.t, t) and np.array_equal(back.q, q)
    assert np.array_equal(back.positions, positions, equal_nan=True)
    assert np.array_equal(back.loads, loads) and back.orientations is None
    assert list(back.extra) == ["true_tip_x", "true_tip_y"]
    assert np.array_equal(back.extra["true_tip_x"], extra["true_tip_x"])
    assert list(back.lines) == [2, 3, 4, 5]
    same = pickle.loads(pickle.dumps(back))
    assert np.array_equal(same.positions, back.positions, equal_nan=True) and same.source == back.source


def test_orientations_and_the_layout_from_the_header():
    t, q, positions = _log(rows=2, sensors=1)
    quat = np.array([[[1.0, 0, 0, 0]], [[np.nan] * 4]])
    log = ctrforce.TrackerLog(t, q, positions, orientations=quat)
    back = ctrforce.TrackerLog.parse(log.to_csv(), "text")
    assert np.array_equal(back.orientations, quat, equal_nan=True)
    with pytest.raises(ctrforce.InputError, match=r"text:1: column 'x_2' but 1 sensor"):
        two = ctrforce.TrackerLog(t, q, np.zeros((2, 2, 3)))
        ctrforce.TrackerLog.parse(two.to_csv(), "text", 2, 1)


def test_wrong_shapes_and_bad_rows_are_errors_naming_them():
    t, q, positions = _log()
    with pytest.raises(ctrforce.InputError, match=r"positions: expected an array of shape \(4, NS, 3\)"):
        ctrforce.TrackerLog(t, q, positions[:, :, :2])
    with pytest.raises(ctrforce.InputError, match=r"q: expected an array of shape \(4, 2n\)"):
        ctrforce.TrackerLog(t, q[:3], positions)
    with pytest.raises(ctrforce.InputError, match=r"orientations: expected an array of shape \(4, 2, 4\)"):
        ctrforce.TrackerLog(t, q, positions, orientations=np.zeros((4, 1, 4)))
    with pytest.raises(ctrforce.InputError, match=r"extra\['a'\]: expected an array of shape \(4,\)"):
        ctrforce.TrackerLog(t, q, positions, extra={"a": np.zeros(3)})
    with pytest.raises(ctrforce.InputError, match=r"extra\['a'\]: not an array of numbers"):
        ctrforce.TrackerLog(t, q, positions, extra={"a": "text"})
    with pytest.raises(ctrforce.InputError, match=r"row 3: time 0 goes backwards"):
        ctrforce.TrackerLog(np.array([0, 0.2, 0, 0.3]), q, positions)
    with pytest.raises(ctrforce.InputError, match=r"extra column 'qw_1'"):
        ctrforce.TrackerLog(t, q, positions, extra={"qw_1": np.zeros(4)})
    with pytest.raises(ctrforce.InputError, match=r"bad.csv:3: column 'beta_1': 'x' is not a number"):
        ctrforce.TrackerLog.parse("t,alpha_1,beta_1,x_1,y_1,z_1\n0,0,0.1,0,0,0\n0,0,x,0,0,0\n", "bad.csv")


def test_the_python_readers_use_it(tmp_path):
    from ctrforce import calibration, replay

    t, q, positions = _log()
    path = tmp_path / "log.csv"
    ctrforce.TrackerLog(t, q, positions, loads=np.zeros((4, 3))).write(str(path))
    sweep = calibration.read_log(path, 2, 2)
    assert sweep.count == 3 and sweep.dropped == 1 and list(sweep.lines) == [2, 4, 5]
    assert np.array_equal(sweep.tip_force, np.zeros((3, 3)))
    rt, rq, rpos, rquat = replay.read_log(path)
    assert np.array_equal(rq, q) and np.array_equal(rpos, positions, equal_nan=True) and rquat is None
