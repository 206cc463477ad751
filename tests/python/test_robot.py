import math
import pathlib
import pickle

import numpy as np
import pytest

import ctrforce
import ctrforce.testing as kit


def test_load_shipped_robot(table2_path):
    r = ctrforce.load_robot(table2_path)
    assert r.tube_count == 3
    assert r.tubes[0].precurvature == pytest.approx(6.46)
    i1 = math.pi / 64 * (0.515e-3**4 - 0.385e-3**4)
    assert r.tubes[0].bending_stiffness == pytest.approx(70e9 * i1, rel=1e-12)
    assert r.sensor_fractions == [1.0]


def test_the_loaders_take_a_path_as_well_as_a_string(root, table2_path):
    assert ctrforce.load_robot(pathlib.Path(table2_path)).tube_count == 3
    assert ctrforce.load_scenario(root / "scenarios" / "paper_constant_tip.toml").samples == 400
    tracker = ctrforce.load_tracker(root / "robots" / "calibration_example" / "truth_tracker.toml")
    assert tracker.units == "mm"
    with pytest.raises(ctrforce.InputError, match="missing.toml"):
        ctrforce.load_robot(pathlib.Path("missing.toml"))


def test_toml_errors_are_value_errors_with_context():
    text = """
[[tube]]
outer_diameter = 0.5e-3
inner_diameter = 0.6e-3
straight_length = 0.1
curved_length = 0.1
youngs_modulus = 70e9
shear_modulus = 26e9
precurvature = 5
"""
    with pytest.raises(
        ctrforce.InputError, match=r"bad.toml: tube 1: inner_diameter = 0.0006 must be < outer_diameter"
    ):
        ctrforce.parse_robot_toml(text, "bad.toml")
    with pytest.raises(ValueError):  # InputError is a ValueError
        ctrforce.parse_robot_toml(text.replace("precurvature = 5", "precurvature = 5\nfoo = 1"), "bad.toml")


def test_actuation_validation(table2_path):
    r = ctrforce.load_robot(table2_path)
    q = ctrforce.Actuation([0, 0, 0], [0.1, 0.12, 0.05])
    with pytest.raises(ctrforce.InputError, match="beta_2 = 0.12 exceeds beta_1 = 0.1"):
        q.validate(r)
    assert np.allclose(ctrforce.Actuation([1, 2, 3], [0.2, 0.1, 0.05]).q, [1, 2, 3, 0.2, 0.1, 0.05])


def test_transition_points(table2_path):
    r = ctrforce.load_robot(table2_path)
    t = ctrforce.transition_points(r, ctrforce.Actuation([0, 0, 0], [0.2, 0.12, 0.06]))
    assert np.allclose(t, [0, 0.01, 0.06, 0.07, 0.1, 0.12, 0.2])


def test_robots_tubes_and_actuations_pickle_exactly():
    """Dask ships them to workers: a robot as its robot file (every digit), validated back."""
    r = kit.paper_table2_robot()
    r.sensor_fractions = [1 / 3, 1.0]
    back = pickle.loads(pickle.dumps(r))
    assert ctrforce.format_robot_toml(back) == ctrforce.format_robot_toml(r)
    assert back.sensor_fractions == r.sensor_fractions and back.name == r.name
    tube = pickle.loads(pickle.dumps(r.tubes[1]))
    assert (tube.outer_diameter, tube.precurvature, tube.length) == (
        r.tubes[1].outer_diameter,
        r.tubes[1].precurvature,
        r.tubes[1].length,
    )
    q = ctrforce.Actuation([0.1, -0.2, 3.0], [0.2, 0.12, 1 / 30])
    q_back = pickle.loads(pickle.dumps(q))
    np.testing.assert_array_equal(q_back.alpha, q.alpha)
    np.testing.assert_array_equal(q_back.beta, q.beta)
    broken = kit.paper_table2_robot()
    broken.tubes = []
    with pytest.raises(ValueError, match="pickled robot"):
        pickle.loads(pickle.dumps(broken))
