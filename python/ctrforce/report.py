"""Reproduce the paper's sec. 5 figures and tables with this project's models.

    python -m ctrforce.report --out report/          # full size (a few minutes)
    python -m ctrforce.report --out report/ --quick  # reduced experiment analogue (CI)

Writes PNG figures (counterparts of the paper's Figs. 4-7, 9, 11, 12, 14, 15) and report.md:
a table of this project's numbers next to the paper's. Everything is computed here: Cosserat
ground truth, the unloaded PCC baseline, and the KPCS estimator.
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np

import ctrforce
from ctrforce import plot

GRID = np.linspace(0.0, 1.0, 41)  # arc length / robot length


def _at(s, positions, x):
    """Positions (len(x), 3) on a sampled backbone at arc lengths x (linear interpolation)."""
    return np.stack([np.interp(x, s, positions[:, c]) for c in range(3)], axis=1)


def _errors_along(shape_s, shape_p, truth):
    beta1 = truth.s[-1]
    return np.linalg.norm(_at(shape_s, shape_p, GRID * beta1) - _at(truth.s, truth.positions, GRID * beta1), axis=1)


SIMULATIONS = [
    # (key, title, scenario file, force locations)
    ("constant_tip", "constant tip force", "paper_constant_tip.toml", [1.0]),
    ("variable_tip", "variable tip force (Wiener)", "paper_variable_tip.toml", [1.0]),
    ("distributed_3", "distributed force, 3 sensors", "paper_distributed_3.toml", None),
    ("distributed_15", "distributed force, 15 sensors", "paper_distributed_15.toml", None),
]


def run_simulation(robot, scenario, forces):
    samples = ctrforce.simulate(robot, scenario)
    forces = forces or list(scenario.sensors)
    est = ctrforce.Estimator(robot, forces, list(scenario.sensors))
    pcc_model = ctrforce.PcsModel(robot, [], [1.0])
    out = {"t": [], "pcc_err": [], "kpcs_err": [], "force": [], "true_force": [], "pcc_tip": [], "kpcs_tip": []}
    for s in samples:
        e = est.update(s.t, s.q, s.measured)
        shape = est.shape()
        pcc = pcc_model.pcc(s.q)
        beta1 = s.q.beta[0]
        out["t"].append(s.t)
        out["pcc_err"].append(_errors_along(pcc.s, pcc.positions, s.truth))
        out["kpcs_err"].append(_errors_along(shape.s, shape.positions, s.truth))
        out["force"].append(e.forces.sum(axis=0))
        out["true_force"].append(s.true_force)
        out["pcc_tip"].append(np.linalg.norm(pcc.tip_position - s.true_tip) / beta1)
        out["kpcs_tip"].append(np.linalg.norm(e.tip - s.true_tip) / beta1)
    out = {k: np.asarray(v) for k, v in out.items()}
    out["beta1"] = np.array([s.q.beta[0] for s in samples])
    # Per-sample time of the C++ loop (Estimator.run), this machine, this run.
    t = np.array([s.t for s in samples])
    q = np.array([s.q.q for s in samples])
    meas = np.array([s.measured.reshape(-1) for s in samples])
    runner = ctrforce.Estimator(robot, forces, list(scenario.sensors))
    t0 = time.perf_counter()
    runner.run(t, q, meas)
    out["us_per_sample"] = 1e6 * (time.perf_counter() - t0) / len(t)
    out["samples"] = samples
    out["estimator_forces"] = forces
    return out


def _percent(stat, a):
    """stat(a) in %, NaN for an empty run."""
    return 100 * stat(a) if len(a) else np.nan


def perturbed(robot, factor):
    tubes = [
        ctrforce.Tube(
            t.outer_diameter,
            t.inner_diameter,
            t.straight_length,
            t.curved_length,
            t.youngs_modulus,
            t.shear_modulus,
            t.precurvature * factor,
        )
        for t in robot.tubes
    ]
    return ctrforce.Robot(tubes, list(robot.sensor_fractions), robot.name + f" (precurvature x{factor})")


def run_experiment(robot, scenario, truth_robot, skip=15):
    """Paper sec. 5.4 analogue: J_e with the known weight vs with the estimated force."""
    samples = ctrforce.simulate(truth_robot, scenario)
    est = ctrforce.Estimator(robot, [1.0], [1.0])
    known_model, tau0 = ctrforce.PcsModel(robot, [1.0], [1.0]), None  # known weight, tracked along the path
    je_known, je_est, forces, true_forces, tips = [], [], [], [], []
    failures, stopped = 0, ""
    for k, s in enumerate(samples):
        try:
            e = est.update(s.t, s.q, s.measured)
        except ctrforce.ConvergenceError as err:  # reported, not hidden: the run stops here
            stopped = f"estimator stopped at sample {k + 1}: {str(err).split(':', 2)[-1].strip()[:90]}"
            break
        beta1 = s.q.beta[0]
        try:
            known, tau0 = known_model.solve(s.q, s.true_force[None, :], tau0)
            je_known.append(np.linalg.norm(known.tip_position - s.true_tip) / beta1)
        except ctrforce.ConvergenceError:  # the known-weight PCS model found no equilibrium here
            je_known.append(np.nan)
            failures, tau0 = failures + 1, None
        je_est.append(np.linalg.norm(e.tip - s.true_tip) / beta1)
        forces.append(e.forces[0])
        true_forces.append(s.true_force)
        tips.append((s.truth.positions, e.tip, e.forces[0]))
    known = np.array(je_known[skip:])
    n = len(je_est)
    return {
        "snaps": [k + 1 for k, s in enumerate(samples) if s.snapped],
        "min_margin": min(s.truth.stability.margin for s in samples),
        "stopped": stopped,
        "known_failures": failures,
        "je_known": known[np.isfinite(known)],
        "je_est": np.array(je_est[skip:]),
        "t": np.array([s.t for s in samples[:n]]),
        "force": np.array(forces),
        "true_force": np.array(true_forces),
        "shapes": tips,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="report", help="output folder (default: report/)")
    ap.add_argument("--quick", action="store_true", help="reduced experiment analogue: path 1, 20 g, 120 samples")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    data = ctrforce.data_dir()
    table2 = ctrforce.load_robot(str(data / "robots" / "paper_table2.toml"))
    table1 = ctrforce.load_robot(str(data / "robots" / "paper_table1.toml"))
    md = ["# ctrforce report: the paper's sec. 5 with this project's models", ""]
    md += [
        f"Generated by `python -m ctrforce.report{' --quick' if args.quick else ''}` (ctrforce {ctrforce.__version__}).",
        "",
    ]

    # --- Simulations (paper sec. 5.2, Table 2 robot) ----------------------------------------
    rows = []
    sims = {}
    for key, title, file, forces in SIMULATIONS:
        # Full size even with --quick: the observer's convergence depends on the sampling density.
        sc = ctrforce.load_scenario(str(data / "scenarios" / file))
        r = run_simulation(table2, sc, forces)
        sims[key] = r
        half = len(r["t"]) // 2
        fig = plot.error_along_backbone(GRID, r["pcc_err"], title=f"Fig. 4: unloaded PCC vs Cosserat, {title}")
        fig.savefig(out / f"fig4_{key}.png", dpi=110)
        plt.close(fig)
        fignum = "9" if key.startswith("distributed") else "7"
        fig = plot.error_along_backbone(
            GRID, r["kpcs_err"][half:], color="C2", title=f"Fig. {fignum}: KPCS (estimated forces) vs Cosserat, {title}"
        )
        fig.savefig(out / f"fig{fignum}_{key}.png", dpi=110)
        plt.close(fig)
        fignum = {"constant_tip": "5", "variable_tip": "6"}.get(key, "8")
        fig = plot.forces_vs_time(
            r["t"],
            r["force"],
            r["true_force"],
            title=f"Fig. {fignum}: {'resultant ' if fignum == '8' else ''}force, {title}",
        )
        fig.savefig(out / f"fig{fignum}_{key}.png", dpi=110)
        plt.close(fig)
        ferr = np.linalg.norm(r["force"][half:] - r["true_force"][half:], axis=1) / np.linalg.norm(
            r["true_force"][half:], axis=1
        )
        rows.append(
            (
                title,
                100 * r["pcc_tip"].mean(),
                100 * (r["kpcs_err"][half:].mean(axis=1) / r["beta1"][half:]).mean(),
                100 * r["kpcs_tip"][half:].mean(),
                100 * ferr.mean(),
                len(r["estimator_forces"]),
                len(r["samples"][0].measured),
                r["us_per_sample"],
            )
        )

    s = sims["constant_tip"]["samples"]
    idx = np.linspace(0, len(s) - 1, 4).astype(int)
    fig = plot.shapes_3d(
        [s[i].truth.positions for i in idx],
        [(s[i].true_tip[None, :], s[i].true_force[None, :]) for i in idx],
        scale=1.0,
        title="Fig. 11 analogue: Cosserat shapes with the tip force (1 m/N)",
    )
    fig.savefig(out / "fig11_shapes.png", dpi=110)
    plt.close(fig)

    md += ["## Simulations (paper sec. 5.2, Table 2 robot)", ""]
    md += [
        "| scenario | unloaded PCC tip error (% of length) | KPCS mean shape error, 2nd half (%) | KPCS tip error, 2nd half (%) "
        "| resultant force error, 2nd half (%) | forces / sensors | us per sample (this run) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        md.append(f"| {r[0]} | {r[1]:.1f} | {r[2]:.3f} | {r[3]:.3f} | {r[4]:.1f} | {r[5]} / {r[6]} | {r[7]:.0f} |")
    md += [
        "",
        "The paper reports an unloaded-model tip error of 25-35 % of the length under its tip loads "
        "and ~10 % under the distributed load (Fig. 4). With estimation, its shape error is about 2.5 % "
        "of the length for the distributed load (Fig. 9). It needs 3.8 / 6.2 / 20 ms per sample "
        "for 1 / 3 / 15 points. This project's benchmark figures are in BENCHMARKS.md.",
        "The distributed cases estimate k point forces. As in the paper, the individual forces need "
        "not match the discretised load (equivalent force sets), but the shape does.",
        "",
    ]
    for key, title, _, _ in SIMULATIONS:
        md.append(f"![Fig. 4 {title}](fig4_{key}.png) ")
    md += [
        "",
        "![Fig. 5](fig5_constant_tip.png) ![Fig. 6](fig6_variable_tip.png)",
        "![Fig. 7a](fig7_constant_tip.png) ![Fig. 7b](fig7_variable_tip.png)",
        "![Fig. 9 (3)](fig9_distributed_3.png) ![Fig. 9 (15)](fig9_distributed_15.png)",
        "![Fig. 11](fig11_shapes.png)",
        "",
    ]

    # --- Experiment analogue (paper sec. 5.4, Table 1 robot) --------------------------------
    truth_robot = perturbed(table1, 1.05)
    paths = [1] if args.quick else [1, 2, 3, 4]
    masses = [20] if args.quick else [10, 20, 40]
    groups, exp_rows, first = {}, [], None
    for p in paths:
        for m in masses:
            sc = ctrforce.load_scenario(str(data / "scenarios" / f"experiment_path{p}_{m}g.toml"))
            sc.noise_rms, sc.noise_seed = 0.5e-3, 100 * p + m
            if args.quick:  # the first 120 samples of the path
                sc.waypoints = [sc.waypoints[0], sc.path()[119].q]
            r = run_experiment(table1, sc, truth_robot)
            groups[f"path {p}, {m} g"] = {"known weight": r["je_known"], "estimated force": r["je_est"]}
            k, e = r["je_known"], r["je_est"]
            exp_rows.append(
                (
                    p,
                    m,
                    _percent(np.mean, k),
                    _percent(np.mean, e),
                    _percent(np.median, k),
                    _percent(np.median, e),
                    r["known_failures"],
                    r["stopped"] or "ran to the end",
                    ", ".join(map(str, r["snaps"])) or "none",
                    r["min_margin"],
                )
            )
            if first is None and m == 20:  # the paper's Figs. 12 and 14: path 1, 20 g
                first = (p, m, r)
    fig = plot.je_boxes(groups, title="Fig. 15: J_e with the known weight vs with the estimated force")
    fig.savefig(out / "fig15_je.png", dpi=110)
    plt.close(fig)
    p, m, r = first
    fig = plot.tip_error_vs_sample(
        {"known weight": r["je_known"], "estimated force": r["je_est"]},
        title=f"Fig. 12 analogue: J_e along path {p}, {m} g (first 15 samples skipped)",
    )
    fig.axes[0].set_ylabel("J_e x 1000 (tip error / length)")
    fig.savefig(out / "fig12_tip_error.png", dpi=110)
    plt.close(fig)
    fig = plot.forces_vs_time(
        r["t"], r["force"], r["true_force"], title=f"Fig. 14: estimated tip force, path {p}, {m} g"
    )
    fig.savefig(out / "fig14_force.png", dpi=110)
    plt.close(fig)

    md += [
        "## Experiment analogue (paper sec. 5.4, Table 1 robot)",
        "",
        "The truth is Cosserat on the two-tube robot with precurvatures +5 % and 0.5 mm tracker "
        "noise. The estimator and the known-weight model use the nominal robot. The first 15 samples "
        "of each path are skipped, as in the paper. J_e = |tip error| / robot length.",
        "",
        "| path | mass | J_e known weight, mean (%) | J_e estimated force, mean (%) | ratio of means "
        "| medians, known / estimated (%) | known-weight PCS without equilibrium (samples) | truth snaps at sample "
        "| smallest truth stability margin | estimator |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p, m, k, e, mk, me, fails, status, snaps, margin in exp_rows:
        md.append(
            f"| {p} | {m} g | {k:.2f} | {e:.2f} | {e / k:.2f} | {mk:.2f} / {me:.2f} | {fails} | {snaps} "
            f"| {margin:.3f} | {status} |"
        )
    lines = []
    for m in masses:
        rows = [r for r in exp_rows if r[1] == m and r[7] == "ran to the end"]  # r[7]: estimator status
        if not rows:
            lines.append(f"- {m} g: the estimator completed none of the runs.")
            continue
        k, e = np.mean([r[2] for r in rows]), np.mean([r[3] for r in rows])
        verdict = "halves it" if e <= 0.5 * k else ("reduces it, but not by half" if e < k else "does not reduce it")
        lines.append(
            f"- {m} g ({len(rows)} of {len(paths)} paths completed): known weight {k:.2f} %, "
            f"estimated force {e:.2f} % (mean of the path means): estimation {verdict}."
        )
    md += ["", "Does estimation halve J_e (the paper's Fig. 15 claim: below half, about 1.5 % of the length)?", ""]
    md += lines
    md += [
        "",
        "The means include each run's load transient after the 15 skipped samples: the estimator "
        "starts force-free, 0.1-0.4 N (3-12 cm of tip deflection) away from the truth. A run the "
        "estimator did not complete stopped where its PCS model found no equilibrium at the "
        "estimated force (the message names the sample). The known-weight model is the nominal PCS "
        "with the true weight, its torsion tracked along the path; at 40 g it often sits on another "
        "equilibrium branch than the truth, or has none.",
        "The truth is on stable equilibria only: the simulator tests the elastic stability of every "
        "sample (the Jacobi test of the energy's second variation; margin 1 at the tip, <= 0 unstable), "
        "starts on the stable equilibrium of lowest energy (of two mirror images, the one the path's "
        "first step favours) and reports a snap only where the stable branch it is on loses stability "
        "or folds (column 'truth snaps'; the energy released is in the log).",
        "",
        "![Fig. 12](fig12_tip_error.png) ![Fig. 14](fig14_force.png) ![Fig. 15](fig15_je.png)",
        "",
    ]
    (out / "report.md").write_text("\n".join(md) + "\n")
    print(f"report written to {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
