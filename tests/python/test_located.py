"""Contacts at unknown points from Python and the command line (ObserverOptions.locate_forces,
``ctrforce estimate --forces free``): the arc lengths and their error bars in the Estimate, the
Trajectory and the estimates CSV; the errors for what cannot be located."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import ctrforce
from test_tracking import simulated


@pytest.fixture(scope="module")
def contact():
    return simulated("tracking_point_contact", 120)


def located():
    o = ctrforce.ObserverOptions()
    o.set("locate_forces", True)
    return o


def test_run_locates_the_contact_and_equals_the_loop(contact):
    robot, scenario, samples = contact
    sensors = list(scenario.sensors)
    tr = ctrforce.Estimator(robot, [1.0], sensors, located()).run(ctrforce.simulated_tracker_log(samples))
    est = ctrforce.Estimator(robot, [1.0], sensors, located())
    one = [est.update(s.t, s.q, s.measured) for s in samples]
    assert tr.locations.shape == tr.location_std.shape == (len(samples), 1)
    assert np.array_equal(tr.locations[:, 0], [e.locations[0] for e in one])
    assert np.array_equal(tr.location_std[:, 0], [e.location_std[0] for e in one])
    truth = np.array([s.loads.point_forces[0][0] for s in samples])
    half = slice(len(samples) // 2, None)
    assert np.median(np.abs(tr.locations[half, 0] - truth[half])) < 5e-3
    assert np.all(tr.location_std[half, 0] > 0)
    fixed = ctrforce.Estimator(robot, [1.0], sensors).run(ctrforce.simulated_tracker_log(samples[:5]))
    assert fixed.locations.shape == (5, 0) and one[0].locations.size == 1


def test_a_located_trajectory_pickles(contact):
    import pickle

    robot, scenario, samples = contact
    tr = ctrforce.Estimator(robot, [1.0], list(scenario.sensors), located()).run(
        ctrforce.simulated_tracker_log(samples[:10])
    )
    back = pickle.loads(pickle.dumps(tr))
    assert np.array_equal(back.locations, tr.locations) and np.array_equal(back.location_std, tr.location_std)


def test_the_cli_writes_the_location_columns(contact, tmp_path, cli):
    robot, scenario, samples = contact
    log = tmp_path / "log.csv"
    ctrforce.simulated_tracker_log(samples[:30]).write(str(log))
    robot_file = Path(__file__).resolve().parents[2] / "robots" / "paper_table2.toml"
    out = tmp_path / "est.csv"
    sensors = ",".join(str(s) for s in scenario.sensors)
    subprocess.run(
        [cli, "estimate", "--robot", str(robot_file), "--log", str(log), "--sensors", sensors, "--forces", "free"]
        + ["--out", str(out)],
        check=True,
    )
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    assert header.index("s_1") == header.index("sfz_1") + 1 and header.index("ss_1") == header.index("s_1") + 1
    assert len(lines) == 31
    s = [float(r.split(",")[header.index("s_1")]) for r in lines[1:]]
    assert all(0 < v <= max(x.q.beta[0] for x in samples[:30]) + 1e-9 for v in s)
    for spec, words in (("free:0", "1..16"), ("line:0", "basis functions"), ("freeze", "free or free:K")):
        r = subprocess.run(
            [cli, "estimate", "--robot", str(robot_file), "--log", str(log), "--sensors", sensors, "--forces", spec],
            capture_output=True,
            text=True,
        )
        assert r.returncode != 0 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr
    r = subprocess.run(
        [cli, "estimate", "--robot", str(robot_file), "--log", str(log), "--sensors", sensors, "--forces", "free"]
        + ["--method", "kpcs"],
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0 and "locate_forces" in r.stderr and "iekf" in r.stderr, r.stderr


def test_the_tracking_table_has_the_located_rows():
    from ctrforce import tracking

    root = Path(__file__).resolve().parents[2]
    text = tracking.located_table(root, scenarios=[("tracking_point_contact", 3)], samples=80)
    rows = [r for r in text.splitlines() if r.startswith("| tracking_point_contact")]
    assert len(rows) == 5 and "free (located)" in rows[0] and "line" in rows[1] and "patch" in rows[2]
    location = float(rows[0].split("|")[5])
    assert 0 <= location < 10  # mm; the fixed rows have none
    assert float(rows[1].split("|")[5]) >= 0 and float(rows[2].split("|")[5]) >= 0  # the loads' centroids
    assert rows[3].split("|")[5].strip() == "-"


def test_the_contact_prior_is_an_option_that_leaves_a_seen_contact_alone(contact):
    # contact_friction bounds a located contact's force along the backbone only where the sensors
    # barely see it; a 60 mN contact bends the robot enough that they do (docs/design.md)
    robot, scenario, samples = contact
    sensors, log = list(scenario.sensors), ctrforce.simulated_tracker_log(samples)
    off = located()
    off.set("contact_friction", 0.0)
    with_prior = ctrforce.Estimator(robot, [1.0], sensors, located()).run(log)
    without = ctrforce.Estimator(robot, [1.0], sensors, off).run(log)
    assert located().contact_friction == 0.3
    assert np.allclose(with_prior.forces, without.forces, rtol=0, atol=1e-6)
    with pytest.raises(ctrforce.InputError, match="contact_friction"):
        off.set("contact_friction", -1.0)


def test_pcs_states_have_the_tangents_at_their_forces():
    import pickle

    robot = ctrforce.load_robot(str(Path(__file__).resolve().parents[2] / "robots" / "paper_table2.toml"))
    q = ctrforce.Actuation([0.7854, 0.0, 0.0], [0.2, 0.12, 0.06])  # the paper path's start
    st, _ = ctrforce.PcsModel(robot, [0.5, 1.0], [1.0]).solve(q, np.array([[0.0, 0.02, 0.0], [0.0, 0.0, 0.0]]))
    assert st.force_tangents.shape == (2, 3)
    assert np.allclose(np.linalg.norm(st.force_tangents, axis=1), 1.0)
    assert np.array_equal(pickle.loads(pickle.dumps(st)).force_tangents, st.force_tangents)
