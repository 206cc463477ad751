"""ctrforce.plot: every helper draws the data it is given, in the units it says (mm, N, %), on a
new figure or on the Axes passed in; checked on the artists, not on a file size."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ctrforce import plot  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def lines_by_label(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def band_limits(collection):
    """(min, max) of the y values of a fill_between band."""
    y = np.concatenate([p.vertices[:, 1] for p in collection.get_paths()])
    return y.min(), y.max()


def test_error_along_backbone_draws_the_mean_and_its_bands_in_mm():
    fraction = np.linspace(0, 1, 5)
    errors = np.array([[0, 1, 2, 3, 4], [0, 3, 4, 5, 8]]) * 1e-3  # m
    fig = plot.error_along_backbone(fraction, errors, label="pcs", color="C2")
    ax = fig.axes[0]
    mean = lines_by_label(ax)["pcs: mean"]
    np.testing.assert_allclose(mean.get_ydata(), [0, 2, 3, 4, 6])
    np.testing.assert_allclose(mean.get_xdata(), fraction)
    minmax, std = ax.collections
    assert band_limits(minmax) == pytest.approx((0.0, 8.0))
    assert band_limits(std) == pytest.approx((0.0, 8.0))  # the tip: mean 6 mm +- 2 mm
    plot.error_along_backbone(fraction, 2 * errors, ax=ax, label="pcc", color="C3")  # the same Axes
    assert {"pcs: mean", "pcc: mean"} <= set(lines_by_label(ax)) and len(fig.axes) == 1
    assert ax.get_ylabel() == "position error (mm)"


def test_forces_vs_time_draws_estimates_truth_and_sigma_bands():
    t = np.array([0.0, 0.1, 0.2])
    est = np.array([[0.1, -0.2, 0.0], [0.2, -0.1, 0.05], [0.3, 0.0, 0.1]])
    true = np.full((3, 3), 0.25)
    std = np.full((3, 3), 0.02)
    ax = plot.forces_vs_time(t, est, true, std=std).axes[0]
    lines = lines_by_label(ax)
    for c, name in enumerate("xyz"):
        np.testing.assert_allclose(lines[f"f{name} estimated"].get_ydata(), est[:, c])
        np.testing.assert_allclose(lines[f"f{name} true"].get_ydata(), true[:, c])
        assert lines[f"f{name} true"].get_linestyle() == "--"
    bands = [c for c in ax.collections if c.get_label().endswith("+- 1 sigma")]
    assert len(bands) == 3
    assert band_limits(bands[0]) == pytest.approx((0.08, 0.32))
    assert ax.get_ylabel() == "force (N)"


def test_shapes_3d_draws_backbones_and_arrows_in_mm_on_equal_axes():
    s = np.linspace(0, 1, 11)
    truth = np.column_stack([0.02 * s**2, 0 * s, 0.1 * s])  # m
    estimate = truth + [0.001, 0.0, 0.0]
    tip = truth[-1:]
    f = np.array([[0.0, 0.2, 0.0]])  # N: 0.2 N at 0.1 m/N -> a 20 mm arrow
    fig = plot.shapes_3d([truth], [(tip, f)], scale=0.1, estimated=[estimate], estimated_forces=[(tip, 0.5 * f)])
    ax = fig.axes[0]
    drawn = {line.get_label(): line for line in ax.get_lines()}
    x, _, z = drawn["truth (Cosserat)"].get_data_3d()
    np.testing.assert_allclose(x, 1e3 * truth[:, 0])
    np.testing.assert_allclose(z, 1e3 * truth[:, 2])
    assert drawn["estimate"].get_linestyle() == "--"
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    assert spans == pytest.approx([100.0] * 3)  # equal axes around the 100 mm backbone
    arrows = ax.collections
    assert len(arrows) == 2
    heads = [np.vstack(a._segments3d).max(axis=0) for a in arrows]  # the arrows' far ends (mm)
    assert heads[0][1] == pytest.approx(20.0) and heads[1][1] == pytest.approx(10.0)


def test_tip_error_vs_sample_in_mm_or_percent():
    e = {"iekf": np.array([0.001, 0.002]), "kpcs": np.array([0.003, 0.0])}
    lines = lines_by_label(plot.tip_error_vs_sample(e).axes[0])
    np.testing.assert_allclose(lines["iekf"].get_ydata(), [1.0, 2.0])
    ax = plot.tip_error_vs_sample({"iekf": np.array([0.001, 0.02])}, relative=True).axes[0]
    np.testing.assert_allclose(lines_by_label(ax)["iekf"].get_ydata(), [0.1, 2.0])
    assert ax.get_ylabel() == "J_e (% of robot length)"


def test_je_boxes_draws_one_box_per_group_and_series_at_the_median_percent():
    groups = {"10 g": {"iekf": [0.01, 0.02, 0.03], "kpcs": [0.1, 0.2, 0.3]}, "20 g": {"iekf": [0.0, 0.04, 0.05]}}
    groups["20 g"]["kpcs"] = [0.5, 0.6, 0.7]
    ax = plot.je_boxes(groups).axes[0]
    medians = sorted(float(line.get_ydata()[0]) for line in ax.get_lines() if len(line.get_ydata()) == 2)
    # boxplot medians are the lines whose two ends sit at the same height; whiskers and caps too
    for m in (2.0, 4.0, 20.0, 60.0):
        assert any(abs(v - m) < 1e-9 for v in medians), (m, medians)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["10 g", "20 g"]


def test_force_band_3d_draws_the_ellipsoid_of_the_covariance_at_the_arrow_head():
    fig = plot.shapes_3d([np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]])])
    ax = fig.axes[0]
    cov = np.diag([0.01**2, 0.02**2, 0.03**2])  # N^2
    plot.force_band_3d(ax, [0.0, 0.0, 0.1], [0.1, 0.0, 0.0], cov, scale=1.0, sigmas=2.0)
    surface = ax.collections[-1]
    v = np.asarray(surface._faces).reshape(-1, 3)  # the surface's quads in data coordinates (mm)
    centre = np.array([100.0, 0.0, 100.0])  # mm: the head of a 0.1 N arrow at 1 m/N
    np.testing.assert_allclose((v.max(axis=0) + v.min(axis=0)) / 2, centre, atol=2.0)
    half = (v.max(axis=0) - v.min(axis=0)) / 2
    np.testing.assert_allclose(half, [20.0, 40.0, 60.0], rtol=0.05)  # 2 sigma, mm at 1 m/N
