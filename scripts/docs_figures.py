"""Draw the docs' 3-D picture of an estimate (docs/figures/estimate_3d.png) and copy the report's
and the studies' figures that the docs show, from the source tree:

    python scripts/docs_figures.py [--report report/] [--accuracy results/] [--placement placement/]

The 3-D picture: the Table 2 robot under the turning tip force of
scenarios/tracking_turning_noisy.toml (0.5 mm tracker noise, one tip sensor), estimated at the
defaults; the exact Cosserat truth, the estimate, both forces and the estimate's 2-sigma band.
The other figures come from `python -m ctrforce.report --out report/` and the two shipped
studies (`ctrforce study --spec studies/accuracy_table2.toml --out results/`, placement_table2).
"""

import argparse
import shutil
from pathlib import Path

import numpy as np

import ctrforce
from ctrforce import plot

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
REPORT = ["fig4_constant_tip", "fig8_distributed_3", "fig9_distributed_15", "fig11_shapes", "fig14_force", "fig15_je"]
STUDY = {"accuracy": ["error_vs_noise", "observability"], "placement": ["layouts"]}
SAMPLE = 150  # a late sample: the noise learned, the force turned by about 65 deg


def estimate_3d(path):
    import matplotlib

    matplotlib.use("Agg")
    robot = ctrforce.load_robot(str(ROOT / "robots" / "paper_table2.toml"))
    scenario = ctrforce.load_scenario(str(ROOT / "scenarios" / "tracking_turning_noisy.toml"))
    scenario.samples = SAMPLE + 1
    samples = ctrforce.simulate(robot, scenario)
    est = ctrforce.Estimator(robot, force_fractions=[1.0], sensor_fractions=[1.0])
    for s in samples:
        e = est.update(s.t, s.q, s.measured)
    last = samples[-1]
    scale = 2.5  # m per N: a 40 mN force is a 100 mm arrow
    fig = plot.shapes_3d(
        [last.truth.positions],
        forces=[(last.true_tip[None, :], last.true_force[None, :])],
        estimated=[est.shape().positions],
        estimated_forces=[(e.tip[None, :], e.forces)],
        scale=scale,
        title=f"estimate at the defaults, t = {last.t:.2f} s",
    )
    plot.force_band_3d(fig.axes[0], e.tip, e.forces[0], e.force_covariance, scale=scale, sigmas=2)
    fig.axes[0].view_init(elev=18, azim=-35)
    fig.set_size_inches(6.4, 5.6)
    fig.axes[0].scatter(*(1e3 * np.asarray(last.measured).T), color="k", s=12, label="tracked point")
    fig.axes[0].legend(fontsize=7)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, help="a report folder to copy the figures from")
    parser.add_argument("--accuracy", type=Path, help="the accuracy study's --out folder")
    parser.add_argument("--placement", type=Path, help="the placement study's --out folder")
    args = parser.parse_args()
    FIGURES.mkdir(parents=True, exist_ok=True)
    estimate_3d(FIGURES / "estimate_3d.png")
    if args.report:
        for name in REPORT:
            shutil.copy(args.report / f"{name}.png", FIGURES / f"{name}.png")
    for kind, folder in (("accuracy", args.accuracy), ("placement", args.placement)):
        if folder:
            for name in STUDY[kind]:
                shutil.copy(folder / f"{name}.png", FIGURES / f"study_{name}.png")


if __name__ == "__main__":
    main()
