import numpy as np
import pytest

import ctrforce
import ctrforce.testing as kit

MODELS = [ctrforce.ShapeModelKind.Cosserat, ctrforce.ShapeModelKind.Pcs, ctrforce.ShapeModelKind.Pcc]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_every_model_gives_the_circular_arc_with_the_same_fields(model):
    robot = ctrforce.Robot([ctrforce.Tube(0.9e-3, 0.7e-3, 0.0, 0.12, 70e9, 26.31e9, 8.0)])
    r = ctrforce.shape(robot, ctrforce.Actuation([0.7], [0.12]), model=model)
    assert r.converged and r.model == model
    assert r.positions.shape == (len(r.s), 3) and len(r.rotations) == len(r.s)
    expected = np.array([kit.circular_arc(8.0, 0.7, s) for s in r.s])
    assert np.abs(r.positions - expected).max() < 1e-6 * 0.12
    np.testing.assert_array_equal(r.tip, r.positions[-1])
    assert np.isfinite(r.residual)


@pytest.mark.parametrize("model", MODELS[:2], ids=lambda m: m.name)
def test_loaded_models_agree_on_the_paper_robot(model):
    robot = kit.paper_table2_robot()
    q = kit.paper_path(0.5)
    loads = ctrforce.Loads.tip(np.array([0.0, 0.03, 0.0]), q.beta[0])
    exact = ctrforce.shape(robot, q, loads)
    r = ctrforce.shape(robot, q, loads, model=model)
    assert np.linalg.norm(r.tip - exact.tip) / q.beta[0] < 1e-3


def test_pcc_refuses_loads_and_truth_along_is_warm_started():
    robot = kit.paper_table2_robot()
    q = kit.paper_path(0.0)
    with pytest.raises(ctrforce.InputError, match="takes no loads"):
        ctrforce.shape(
            robot, q, ctrforce.Loads.tip(np.array([0.0, 0.01, 0.0]), q.beta[0]), model=ctrforce.ShapeModelKind.Pcc
        )
    truth = kit.truth_along(robot, kit.paper_path, 5, 0.01, lambda q, t: ctrforce.Loads(), [0.5, 1.0])
    assert [s.t for s in truth] == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04])
    assert truth[0].measured.shape == (2, 3)
    np.testing.assert_allclose(truth[-1].measured[1], truth[-1].truth.tip_position, atol=1e-12)


def test_every_result_names_its_tip_tip():
    robot = kit.paper_table2_robot()
    q = kit.paper_path(0.2)
    cos = ctrforce.CosseratSolver(robot).solve(q, ctrforce.Loads())
    pcs = ctrforce.pcs_shape(robot, q, ctrforce.Loads())
    shp = ctrforce.shape(robot, q)
    np.testing.assert_array_equal(cos.tip, cos.tip_position)
    np.testing.assert_array_equal(pcs.tip, pcs.tip_position)
    np.testing.assert_allclose(shp.tip, cos.tip, atol=1e-12)


def test_shape_options_reach_each_model():
    """ShapeOptions carries the Cosserat and PCS options: finer PCS pieces come closer to the
    exact shape (PCS converges to Cosserat), the output spacing sets the points returned."""
    robot = kit.paper_table2_robot()
    q = kit.paper_path(0.5)
    loads = ctrforce.Loads.tip(np.array([0.0, 0.03, 0.0]), q.beta[0])
    exact = ctrforce.shape(robot, q, loads)
    errors = []
    for pieces in (1, 8):
        options = ctrforce.ShapeOptions()
        options.pcs.pieces_per_section = pieces
        r = ctrforce.shape(robot, q, loads, model=ctrforce.ShapeModelKind.Pcs, options=options)
        errors.append(np.linalg.norm(r.tip - exact.tip))
    assert errors[1] < 0.25 * errors[0], errors
    options = ctrforce.ShapeOptions()
    options.cosserat.output_spacing = 0.02
    coarse = ctrforce.shape(robot, q, loads, options=options)
    assert np.diff(coarse.s).max() <= 0.02 + 1e-12 and len(coarse.s) < len(exact.s) / 5
    np.testing.assert_allclose(coarse.tip, exact.tip, atol=1e-6)
