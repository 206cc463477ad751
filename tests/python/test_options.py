"""Options from Python through the option tables (cpp/bind_options.hpp): attribute assignment,
set(), to_dict() / from_dict() and pickling apply each key's rule, take a choice by its name in
options files, and name the struct and the key on error, leaving the options unchanged."""

import pickle

import numpy as np
import pytest

import ctrforce
import ctrforce.testing as kit

OPTION_TYPES = [ctrforce.ObserverOptions, ctrforce.PcsOptions, ctrforce.CosseratOptions]


@pytest.mark.parametrize("cls", OPTION_TYPES)
def test_every_key_round_trips_through_a_dict_and_pickle(cls):
    o = cls()
    d = o.to_dict()
    assert len(d) >= 5 and all(isinstance(k, str) for k in d)
    assert cls.from_dict(d) == o
    assert pickle.loads(pickle.dumps(o)) == o
    changed = cls.from_dict(d)
    key = next(k for k, v in d.items() if isinstance(v, float) and v > 0)
    changed.set(key, d[key] / 2)
    assert changed != o and pickle.loads(pickle.dumps(changed)) == changed


def test_set_applies_the_rule_and_leaves_the_options_unchanged_on_error():
    o = ctrforce.ObserverOptions()
    o.set("position_noise", 3e-4)
    o.set("method", "kpcs")
    assert o.position_noise == 3e-4 and o.method == ctrforce.EstimatorMethod.Kpcs
    before = o.to_dict()
    assert before["method"] == "kpcs" and before["switching"] == "state"
    for key, value, message in [
        ("position_noise", -1.0, "ObserverOptions: position_noise = -1 must be a number 0 or in"),
        ("position_nosie", 1e-3, "unknown key 'position_nosie' \\(keys: method, "),
        ("position_noise", "1e-3", "position_noise must be a number, got '1e-3'"),
        ("method", "ekf", "'ekf' is not one of iekf, kpcs"),
        ("method", 1, "method takes one of its names"),
        ("dwell_samples", 2.5, "dwell_samples must be an integer, got 2.5"),
        ("dwell_samples", 0, "dwell_samples = 0 must be an integer"),
    ]:
        with pytest.raises(ctrforce.InputError, match=message):
            o.set(key, value)
    assert o.to_dict() == before


def test_attribute_assignment_is_checked_like_a_config_file():
    o = ctrforce.CosseratOptions()
    with pytest.raises(ValueError, match="CosseratOptions: relative_tolerance = 0 must be"):
        o.relative_tolerance = 0.0
    with pytest.raises(ValueError, match="stability_check must be True or False, got 1"):
        o.stability_check = 1
    assert o.relative_tolerance == ctrforce.CosseratOptions().relative_tolerance
    o.max_iterations = np.int64(40)  # numpy scalars are numbers too
    o.relative_tolerance = np.float32(1e-5)
    o.stability_check = np.bool_(False)
    assert o.max_iterations == 40 and isinstance(o.max_iterations, int)
    assert o.relative_tolerance == pytest.approx(1e-5) and o.stability_check is False


def test_options_from_a_dict_drive_the_estimator_as_set_by_attribute():
    robot = kit.paper_table2_robot()
    by_dict = ctrforce.ObserverOptions.from_dict({"method": "kpcs", "theta": 15.0, "dwell_samples": 20})
    by_attr = ctrforce.ObserverOptions()
    by_attr.set_choice("method", "kpcs")
    by_attr.theta = 15.0
    by_attr.dwell_samples = 20
    assert by_dict == by_attr
    q = ctrforce.Actuation([0.0, 0.0, 0.0], [0.2, 0.12, 0.06])
    tip = ctrforce.pcs_shape(robot, q, ctrforce.Loads()).tip
    for opt in (by_dict, pickle.loads(pickle.dumps(by_dict))):
        est = ctrforce.Estimator(robot, [1.0], [1.0], opt)
        e = est.update(0.0, q, tip.reshape(1, 3))
        assert np.all(np.isfinite(e.forces))
    with pytest.raises(ValueError, match="ObserverOptions: unknown key 'omega'"):
        ctrforce.ObserverOptions.from_dict({"omega": 1.0})
