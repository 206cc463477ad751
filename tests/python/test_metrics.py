"""ctrforce.metrics: the bound scores, against the numpy definitions they replaced."""

import numpy as np
import pytest

import ctrforce

rng = np.random.default_rng(5)
N = 60
F = rng.normal(0, 0.05, (N, 3))
FT = np.tile([0.0, 0.1, -0.05], (N, 1))
FT[:10] = 0.0  # contact from sample 10
MASK = np.arange(N) >= 15


def test_the_force_errors_are_the_definitions():
    m = ctrforce.metrics
    err = np.linalg.norm(F - FT, axis=1)
    rms = np.sqrt(np.mean(np.sum(FT[MASK] ** 2, axis=1)))
    assert m.force_error_of_rms_force(F, FT, MASK) == pytest.approx(np.mean(err[MASK]) / rms, rel=1e-14)
    rel = err[MASK] / np.linalg.norm(FT[MASK], axis=1)
    assert m.mean_relative_force_error(F, FT, MASK) == pytest.approx(np.mean(rel), rel=1e-14)
    mag, angle = m.mean_force_error(F, FT, MASK)
    fm, tm = F[MASK].mean(axis=0), FT[MASK].mean(axis=0)
    assert mag == pytest.approx(abs(np.linalg.norm(fm) - np.linalg.norm(tm)) / np.linalg.norm(tm), rel=1e-12)
    cos = fm @ tm / np.linalg.norm(fm) / np.linalg.norm(tm)
    assert angle == pytest.approx(np.degrees(np.arccos(cos)), rel=1e-9)
    tangent = np.tile([0.0, 0.0, 1.0], (N, 1))
    of_force, of_lateral = m.lateral_force_error(F, FT, tangent, MASK)
    lat = (F - FT)[:, :2]
    assert of_force == pytest.approx(np.mean(np.linalg.norm(lat[MASK], axis=1)) / rms, rel=1e-14)
    assert of_lateral == pytest.approx(
        np.mean(np.linalg.norm(lat[MASK], axis=1)) / np.sqrt(np.mean(np.sum(FT[MASK, :2] ** 2, axis=1))), rel=1e-14
    )


def test_tip_error_coverage_settle_and_release():
    m = ctrforce.metrics
    tip, true_tip, beta = rng.normal(0, 0.1, (N, 3)), rng.normal(0, 0.1, (N, 3)), np.full(N, 0.2)
    assert np.allclose(m.tip_error(tip, true_tip, beta), np.linalg.norm(tip - true_tip, axis=1) / 0.2, rtol=1e-15)
    sd = np.full((N, 3), 0.05)
    assert np.allclose(m.coverage(F, FT, sd, MASK), np.mean(np.abs(F - FT)[MASK] <= 0.05, axis=0))
    est = FT.copy()
    est[10:14] = 0.0  # four samples late
    assert m.settle_samples(est, FT, 10) == 4
    gone = FT.copy()
    gone[40:] = 0.0
    assert m.left_after_release(FT, gone, 40) == pytest.approx(1.0)
    with pytest.raises(ctrforce.InputError, match=r"force: expected an array of shape \(N, 3\)"):
        m.force_error_of_rms_force(F[:, :2], FT)
    with pytest.raises(ctrforce.InputError, match="metrics.coverage: 60 and 59 samples"):
        m.coverage(F, FT[1:], sd)


def test_estimates_give_their_standard_deviations():
    from ctrforce.testing import paper_table2_robot

    robot = paper_table2_robot()
    sc = ctrforce.parse_scenario_toml(
        "samples = 2\ndt = 0.01\nsensors = [0.5, 1.0]\n[path]\n"
        "waypoints = [[0.785, 0, 0, 0.2, 0.12, 0.06], [0.8, 0, 0, 0.2, 0.12, 0.06]]\n"
        '[[load]]\ntype = "tip"\nforce = [0.0, 0.03, 0.0]\n'
    )
    s = ctrforce.simulate(robot, sc)[0]
    est = ctrforce.Estimator(robot, [0.5, 1.0], [0.5, 1.0])
    e = est.update(s.t, s.q, s.measured)
    cov = np.asarray(e.force_covariance)
    assert np.allclose(e.force_std, np.sqrt(np.diag(cov)).reshape(2, 3))
    S = cov.reshape(2, 3, 2, 3).sum(axis=(0, 2))
    assert np.allclose(e.resultant_force_std, np.sqrt(np.diag(S)))
