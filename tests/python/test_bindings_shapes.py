"""Wrong array shapes from Python are InputErrors naming the argument, never heap damage: each
call is followed by a valid one on the same object, which must still work."""

import numpy as np
import pytest

import ctrforce
import ctrforce.testing as kit


@pytest.fixture(scope="module")
def robot():
    return kit.paper_table2_robot()


@pytest.mark.parametrize("shape", [(1, 2), (1, 4), (2, 3), (3, 1), (1, 3, 1), (0, 3)])
def test_estimator_update_rejects_wrong_measured_shapes(robot, shape):
    est = ctrforce.Estimator(robot, [1.0], [1.0])
    q = kit.paper_path(0.0)
    with pytest.raises(ctrforce.InputError, match=r"measured: expected an array of shape \(1, 3\)"):
        est.update(0.0, q, np.zeros(shape))
    tip = ctrforce.shape(robot, q).tip
    e = est.update(0.0, q, tip)  # a flat (3,) is one sensor
    assert np.linalg.norm(e.tip - tip) < 1e-3
    dropout = est.update(0.01, q, np.array([np.nan, 0.0, 0.0]))  # NaN: a dropout, predicted
    assert dropout.status == ctrforce.SampleStatus.Predicted
    assert np.all(np.isfinite(dropout.forces))
    with pytest.raises(ctrforce.InputError, match="non-finite"):
        est.update(0.02, q, np.array([np.inf, 0.0, 0.0]))


@pytest.mark.parametrize("shape", [(3, 1), (2, 3), (1, 2), (6,)])
def test_pcs_model_rejects_wrong_force_shapes(robot, shape):
    m = ctrforce.PcsModel(robot, [1.0], [1.0])
    q = kit.paper_path(0.5)
    tau0 = np.zeros(3)
    for call in (lambda F: m.evaluate(q, F, tau0), lambda F: m.solve(q, F), lambda F: m.jacobians(q, F, tau0)):
        with pytest.raises(ctrforce.InputError, match=r"forces: expected an array of shape \(1, 3\)"):
            call(np.zeros(shape))
    assert m.evaluate(q, np.array([0.0, 0.01, 0.0]), tau0).converged
    assert m.jacobians(q, np.zeros((1, 3)), tau0).J_tauF.shape == (3, 3)
