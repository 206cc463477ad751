"""Reproduce the paper's sec. 5 figures and tables with this project's models.

    python -m ctrforce.report --out report/          # full size (about a minute)
    python -m ctrforce.report --out report/ --quick  # reduced experiment analogue (CI)
    python -m ctrforce.report --out report/ --workers 2   # scenario runs on a local Dask cluster
    python -m ctrforce.report --out report/ --both-studies  # the Table 1 defaults study too

The experiment-analogue runs (with the nominal and the calibrated robot) and the tracking
benchmark's scenarios are engine tasks (ctrforce.engine): serial by default, on a local Dask
cluster with --workers N, on an existing one with --scheduler; the results are the same.

Writes PNG figures (counterparts of the paper's Figs. 4-9, 11, 12, 14, 15) and report.md:
tables of this project's numbers next to the paper's, for both estimation methods (the paper's
switched observer, kpcs, and the iterated Kalman estimator, iekf), and the tracking benchmark.
Everything is computed here: Cosserat ground truth, the unloaded PCC baseline, the estimators.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib

import numpy as np

import ctrforce
from ctrforce import engine, plot, tracking

GRID = np.linspace(0.0, 1.0, 41)  # arc length / robot length


def _errors_along(shape_s, shape_p, truth):
    return tracking.errors_along(shape_s, shape_p, truth, GRID)


SIMULATIONS = [
    # (key, title, scenario file, force locations)
    ("constant_tip", "constant tip force", "paper_constant_tip.toml", [1.0]),
    ("variable_tip", "variable tip force (Wiener)", "paper_variable_tip.toml", [1.0]),
    ("distributed_3", "distributed force, 3 sensors", "paper_distributed_3.toml", None),
    ("distributed_15", "distributed force, 15 sensors", "paper_distributed_15.toml", None),
]


METHODS = ("kpcs", "iekf")
COLORS = {"kpcs": "C2", "iekf": "C1"}


def options_for(method, scenario=None):
    """Estimator options of `method`: with a simulated log's `scenario` the iekf is told its
    noise (tracking.iekf_noise); otherwise, and for kpcs, the defaults."""
    opt = ctrforce.ObserverOptions()
    opt.set_choice("method", method)  # InputError for a name other than iekf / kpcs
    if method == "iekf" and scenario is not None:
        for k, v in tracking.iekf_noise(scenario).items():
            opt.set(k, v)
    return opt


def run_simulation(robot, scenario, forces, method="kpcs", samples=None):
    """Estimate one simulated scenario with `method` and return the report's per-sample arrays.

    forces: force locations as fractions of beta_1 (default: the scenario's sensors); samples:
    precomputed ``ctrforce.simulate`` output. The dict holds t (s), pcc_err / est_err (shape errors,
    m), force / force_std / true_force (N), pcc_tip / est_tip (tip error / beta_1), beta1 (m),
    us_per_sample (median update time here), shapes, point_forces and samples.
    """
    samples = samples if samples is not None else ctrforce.simulate(robot, scenario)
    forces = forces or list(scenario.sensors)
    est = ctrforce.Estimator(robot, forces, list(scenario.sensors), options_for(method, scenario))
    tr = est.run(ctrforce.simulated_tracker_log(samples, orientations=False), shapes=-1)
    pcc_model = ctrforce.PcsModel(robot, [], [1.0])
    pcc = [pcc_model.pcc(s.q) for s in samples]
    beta1 = np.array([s.q.beta[0] for s in samples])
    true_tip = np.array([s.true_tip for s in samples])
    return {
        "t": tr.t,
        "pcc_err": np.array([_errors_along(p.s, p.positions, s.truth) for p, s in zip(pcc, samples)]),
        "est_err": np.array([_errors_along(sh.s, sh.positions, s.truth) for sh, s in zip(tr.shapes, samples)]),
        "force": tr.resultant_force,
        "force_std": tr.resultant_force_std,
        "true_force": np.array([s.true_force for s in samples]),
        "pcc_tip": np.linalg.norm(np.array([p.tip_position for p in pcc]) - true_tip, axis=1) / beta1,
        "est_tip": np.linalg.norm(tr.tip - true_tip, axis=1) / beta1,
        "beta1": beta1,
        "shapes": [sh.positions for sh in tr.shapes],
        "point_forces": [(np.asarray(sh.positions)[-1:], f[None, :]) for sh, f in zip(tr.shapes, tr.resultant_force)],
        "us_per_sample": 1e6 * float(np.median(tr.update_seconds)),  # this machine, this run
        "samples": samples,
        "estimator_forces": forces,
    }


def _percent(stat, a):
    """stat(a) in %, NaN for an empty run."""
    return 100 * stat(a) if len(a) else np.nan


def perturbed(robot, factor):
    """A copy of `robot` with every precurvature multiplied by `factor` (model-mismatch truth)."""
    k = [t.precurvature * factor for t in robot.tubes]
    return ctrforce.calibration.modified_robot(robot, precurvature=k, name=robot.name + f" (precurvature x{factor})")


TRACKER_NOISE_ONLY = "iekf, told only the tracker noise"


def run_experiment(robot, scenario, truth_robot, skip=15, iekf_options=None):
    """Paper sec. 5.4 analogue: J_e with the known weight vs with the force estimated by each
    method (same simulated log). iekf_options: the iekf's options instead of the defaults."""
    samples = ctrforce.simulate(truth_robot, scenario)
    known_model, tau0 = ctrforce.PcsModel(robot, [1.0], [1.0]), None  # known weight, tracked along the path
    je_known, failures = [], 0
    for s in samples:
        try:
            known, tau0 = known_model.solve(s.q, s.true_force[None, :], tau0)
            je_known.append(np.linalg.norm(known.tip_position - s.true_tip) / s.q.beta[0])
        except ctrforce.ConvergenceError:  # the known-weight PCS model found no equilibrium here
            je_known.append(np.nan)
            failures, tau0 = failures + 1, None
    known = np.array(je_known[skip:])
    out = {
        "snaps": [k + 1 for k, s in enumerate(samples) if s.snapped],
        "min_margin": min(s.truth.stability.margin for s in samples),
        "known_failures": failures,
        "je_known": known[np.isfinite(known)],
        "t": np.array([s.t for s in samples]),
        "true_force": np.array([s.true_force for s in samples]),
        "methods": {},
    }
    # At the defaults (the iekf learns the tracker noise and the force intensity from the log),
    # and the iekf once more told the tracker noise.
    runs = {m: options_for(m) for m in METHODS} | {TRACKER_NOISE_ONLY: options_for("iekf", scenario)}
    if iekf_options is not None:
        runs["iekf"] = iekf_options
    log = ctrforce.simulated_tracker_log(samples, orientations=False)
    for method, options in runs.items():
        out["methods"][method] = _experiment_method(
            ctrforce.Estimator(robot, [1.0], [1.0], options), log, samples, skip
        )
    return out


def _experiment_method(est, log, samples, skip):
    """One method's figures of an experiment-analogue run (run_experiment)."""
    try:
        tr = est.run(log)
    except ctrforce.ConvergenceError as err:  # only a run that cannot start throws
        return {
            "je": np.array([]),
            "force": np.zeros((0, 3)),
            "force_std": np.zeros((0, 3)),
            "force_sigma": np.zeros((0, 3)),
            "position_noise": np.array([]),
            "no_equilibrium": 0,
            "stopped": f"stopped: {err}",
        }
    beta1 = np.array([s.q.beta[0] for s in samples])
    je = np.linalg.norm(tr.tip - np.array([s.true_tip for s in samples]), axis=1) / beta1
    nan = np.full((len(samples), 3), np.nan)
    return {
        "je": je[skip:],
        "force": tr.forces[:, 0, :],
        "force_std": tr.resultant_force_std,
        "force_sigma": tr.force_std[:, 0, :] if tr.error_bars else nan,  # the first force's (NaN: no error bars)
        "position_noise": tr.position_noise[:, 0] if tr.position_noise.shape[1] else nan[:, 0],  # as weighed
        "no_equilibrium": sum(str(st) == str(ctrforce.SampleStatus.NoEquilibrium) for st in tr.status),
        "stopped": "",
    }


def experiment_scenario(data, path, mass, quick):
    """Table 3 path `path` with `mass` g, 0.5 mm tracker noise (seed 100 path + mass); quick: the
    first 120 samples."""
    sc = ctrforce.load_scenario(str(pathlib.Path(data) / "scenarios" / f"experiment_path{path}_{mass}g.toml"))
    sc.noise_rms_3d, sc.noise_seed = 0.5e-3, 100 * path + mass
    if quick:
        sc.waypoints = [sc.waypoints[0], sc.path()[119].q]
    return sc


def experiment_task(item):
    """One experiment-analogue run as an engine task (the robots travel pickled)."""
    scenario = experiment_scenario(item["data"], item["path"], item["mass"], item["quick"])
    return run_experiment(item["robot"], scenario, item["truth"])


def run_experiments(eng, robot, truth_robot, runs, data, quick):
    """run_experiment for each (path, mass) of `runs` on the engine, in order. A run that fails
    stops the report with its error (the report needs every run)."""
    items = [
        {
            "robot": robot,
            "truth": truth_robot,
            "data": str(data),
            "path": p,
            "mass": m,
            "quick": quick,
        }
        for p, m in runs
    ]
    out = []
    for (p, m), o in zip(runs, eng.map(experiment_task, items)):
        if not o.ok:
            raise RuntimeError(f"report: experiment analogue, path {p}, {m} g: {o.error}")
        out.append(o.value)
    return out


def main(argv=None):
    """``python -m ctrforce.report [--out DIR] [--quick] [--workers N | --scheduler ADDR]``: write
    report.md and the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="report", help="output folder (default: report/)")
    ap.add_argument("--quick", action="store_true", help="reduced experiment analogue: path 1, 20 g, 120 samples")
    ap.add_argument(
        "--workers",
        type=int,
        default=0,
        help="run the scenario tasks on a local Dask cluster of N processes (default 0: serial)",
    )
    ap.add_argument("--scheduler", help="run the scenario tasks on this Dask scheduler (tcp://host:8786)")
    ap.add_argument(
        "--both-studies",
        action="store_true",
        help="run the defaults study of the Table 1 robot too (about 15 min on 2 workers; default: Table 2's)",
    )
    args = ap.parse_args(argv)
    with engine.Engine(workers=args.workers, scheduler=args.scheduler, label="report") as eng:
        return _main(args, eng)


def _main(args, eng):
    import matplotlib

    matplotlib.use("Agg")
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
    md += simulations_section(out, data, table2)
    md += tracking_section(data, args.quick, eng)
    truth_robot = perturbed(table1, 1.05)
    lines, exp_rows = experiment_section(out, data, table1, truth_robot, args.quick, eng)
    md += lines
    md += calibration_section(table1, truth_robot, exp_rows, data, quick=args.quick, eng=eng)
    md += defaults_section(data, args.quick, args.both_studies, eng)
    (out / "report.md").write_text("\n".join(md) + "\n")
    print(f"report written to {out / 'report.md'}")
    return 0


def simulations_section(out, data, robot):
    """Paper sec. 5.2 (Table 2 robot): Figs. 4-9 and 11 into `out`; returns the report.md lines."""
    rows, sims = [], {}
    for key, title, file, forces in SIMULATIONS:
        # Full size even with --quick: the observer's convergence depends on the sampling density.
        sc = ctrforce.load_scenario(str(data / "scenarios" / file))
        samples = ctrforce.simulate(robot, sc)
        sims[key] = {m: run_simulation(robot, sc, forces, m, samples) for m in METHODS}
        _simulation_figures(out, key, title, sims[key])
        rows += [_simulation_row(title, m, sims[key][m]) for m in METHODS]
    _shapes_figure(out, sims["constant_tip"]["iekf"])
    return _simulation_md(rows)


def _save(fig, path):
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)


def _simulation_figures(out, key, title, res):
    """Figs. 4 (the unloaded model), 7 / 9 (the estimated shapes) and 5 / 6 / 8 (the forces)."""
    import matplotlib.pyplot as plt

    half = len(res[METHODS[0]]["t"]) // 2
    title4 = f"Fig. 4: unloaded PCC vs Cosserat, {title}"
    _save(plot.error_along_backbone(GRID, res[METHODS[0]]["pcc_err"], title=title4), out / f"fig4_{key}.png")
    fignum = "9" if key.startswith("distributed") else "7"
    fig = None
    for m in METHODS:
        fig = plot.error_along_backbone(
            GRID,
            res[m]["est_err"][half:],
            ax=fig.axes[0] if fig else None,
            color=COLORS[m],
            label=m,
            title=f"Fig. {fignum}: estimated shape vs Cosserat, 2nd half, {title}",
        )
    _save(fig, out / f"fig{fignum}_{key}.png")
    fignum = {"constant_tip": "5", "variable_tip": "6"}.get(key, "8")
    fig, axes = plt.subplots(1, len(METHODS), figsize=(11, 4.2), sharey=True)
    for ax, m in zip(axes, METHODS):
        r = res[m]
        plot.forces_vs_time(
            r["t"],
            r["force"],
            r["true_force"],
            ax=ax,
            std=r["force_std"] if r["force_std"].any() else None,
            title=f"{m}: {'resultant ' if fignum == '8' else ''}force",
        )
    fig.suptitle(f"Fig. {fignum}: {title}")
    fig.tight_layout()
    _save(fig, out / f"fig{fignum}_{key}.png")


def _simulation_row(title, method, r):
    """One row of the simulations table: errors over the second half of the run."""
    half = len(r["t"]) // 2
    return (
        title,
        method,
        100 * r["pcc_tip"].mean(),
        100 * (r["est_err"][half:].mean(axis=1) / r["beta1"][half:]).mean(),
        100 * r["est_tip"][half:].mean(),
        100 * ctrforce.metrics.mean_relative_force_error(r["force"][half:], r["true_force"][half:]),
        len(r["estimator_forces"]),
        len(r["samples"][0].measured),
        r["us_per_sample"],
    )


def _shapes_figure(out, r):
    """Fig. 11 analogue: four Cosserat shapes along the path and the iekf's estimates."""
    s = r["samples"]
    idx = np.linspace(0, len(s) - 1, 4).astype(int)
    fig = plot.shapes_3d(
        [s[i].truth.positions for i in idx],
        [(s[i].true_tip[None, :], s[i].true_force[None, :]) for i in idx],
        scale=1.0,
        estimated=[r["shapes"][i] for i in idx],
        estimated_forces=[r["point_forces"][i] for i in idx],
        title="Fig. 11 analogue: Cosserat shapes and the iekf estimate, tip force (1 m/N)",
    )
    _save(fig, out / "fig11_shapes.png")


def _simulation_md(rows):
    """The simulations section of report.md: the table of `rows` and the figures."""
    md = ["## Simulations (paper sec. 5.2, Table 2 robot)", ""]
    md += [
        "Both methods on the same logs: `kpcs` (the paper's switched observer, at its defaults) and "
        "`iekf` (the iterated Kalman estimator, the default, told the logs are noise-free: "
        "`position_noise = 1e-5`).",
        "",
        "| scenario | method | unloaded PCC tip error (% of length) | mean shape error, 2nd half (%) "
        "| tip error, 2nd half (%) | resultant force error, 2nd half (%) | forces / sensors | us per sample (this run) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        md.append(
            f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.3f} | {r[4]:.3f} | {r[5]:.1f} | {r[6]} / {r[7]} | {r[8]:.0f} |"
        )
    md += [
        "",
        "The paper reports an unloaded-model tip error of 25-35 % of the length under its tip loads "
        "and ~10 % under the distributed load (Fig. 4). With estimation, its shape error is about 2.5 % "
        "of the length for the distributed load (Fig. 9). It needs 3.8 / 6.2 / 20 ms per sample "
        "for 1 / 3 / 15 points. This project's benchmark figures are in BENCHMARKS.md.",
        "The distributed cases estimate k point forces. As in the paper, the individual forces need "
        "not match the discretised load (equivalent force sets), but the shape does. Bands: the "
        "spread over the samples (min-max, and mean +- 1 std); in the force plots the iekf's +- 1 "
        "sigma error bars.",
        "",
    ]
    for key, title, _, _ in SIMULATIONS:
        md.append(f"![Fig. 4 {title}](fig4_{key}.png) ")
    md += [
        "",
        "![Fig. 5](fig5_constant_tip.png) ![Fig. 6](fig6_variable_tip.png)",
        "![Fig. 8 (3)](fig8_distributed_3.png) ![Fig. 8 (15)](fig8_distributed_15.png)",
        "![Fig. 7a](fig7_constant_tip.png) ![Fig. 7b](fig7_variable_tip.png)",
        "![Fig. 9 (3)](fig9_distributed_3.png) ![Fig. 9 (15)](fig9_distributed_15.png)",
        "![Fig. 11](fig11_shapes.png)",
        "",
    ]
    return md


def tracking_section(data, quick, eng):
    """The tracking benchmark's tables (forces that change); returns the report.md lines."""
    quick_tracking = [("tracking_contact_noisy", None)] if quick else None
    return [
        "## Tracking: forces that change (contact onset and release, sliding, wandering)",
        "",
        "Scored from sample 20 and outside the 10 samples after each onset or release "
        "(`python -m ctrforce.tracking`; the definitions are in its docstring)"
        + (", reduced to one scenario with `--quick`." if quick else "."),
        "",
        tracking.table(data, scenarios=quick_tracking, engine=eng),
        "",
        "What a 6-DOF tip coil's axis adds (0.5 mm / 0.5 deg noise):",
        "",
        tracking.orientation_table(data, samples=150 if quick else None),
        "",
        "Contacts at unknown points: one located contact (`--forces free`) against fixed locations, "
        "the iekf at its defaults (told nothing):",
        "",
        tracking.located_table(
            data, scenarios=[("tracking_point_contact", 3)] if quick else None, samples=150 if quick else None
        ),
        "",
    ]


def experiment_section(out, data, robot, truth_robot, quick, eng):
    """Paper sec. 5.4 analogue (Table 1 robot): Figs. 12, 14 and 15 into `out`; returns the
    report.md lines and the runs as (path, mass, run_experiment's dict)."""
    paths = [1] if quick else [1, 2, 3, 4]
    masses = [20] if quick else [10, 20, 40]
    runs = [(p, m) for p in paths for m in masses]
    exp_rows = [(p, m, r) for (p, m), r in zip(runs, run_experiments(eng, robot, truth_robot, runs, data, quick))]
    _experiment_figures(out, exp_rows)
    return _experiment_table(exp_rows) + _experiment_verdicts(exp_rows, masses, paths) + EXPERIMENT_NOTES, exp_rows


def _experiment_figures(out, exp_rows):
    """Fig. 15 (J_e of every run), and Figs. 12 and 14 of the paper's run (path 1, 20 g)."""
    import matplotlib.pyplot as plt

    groups = {
        f"path {p}, {m} g": {"known weight": r["je_known"]}
        | {f"estimated ({k})": r["methods"][k]["je"] for k in METHODS}
        for p, m, r in exp_rows
    }
    _save(
        plot.je_boxes(groups, title="Fig. 15: J_e with the known weight vs with the estimated force"),
        out / "fig15_je.png",
    )
    p, m, r = next(row for row in exp_rows if row[1] == 20)
    fig = plot.tip_error_vs_sample(
        {"known weight": r["je_known"]} | {f"estimated ({meth})": r["methods"][meth]["je"] for meth in METHODS},
        relative=True,
        title=f"Fig. 12 analogue: J_e along path {p}, {m} g (first 15 samples skipped)",
    )
    _save(fig, out / "fig12_tip_error.png")
    fig, axes = plt.subplots(1, len(METHODS), figsize=(11, 4.2), sharey=True)
    for ax, meth in zip(axes, METHODS):
        rm = r["methods"][meth]
        n = len(rm["force"])
        plot.forces_vs_time(
            r["t"][:n],
            rm["force"],
            r["true_force"][:n],
            ax=ax,
            std=rm["force_std"] if rm["force_std"].any() else None,
            title=meth,
        )
    fig.suptitle(f"Fig. 14: estimated tip force, path {p}, {m} g")
    fig.tight_layout()
    _save(fig, out / "fig14_force.png")


def _experiment_table(exp_rows):
    """The experiment-analogue table of report.md, one row per (path, mass)."""
    md = [
        "## Experiment analogue (paper sec. 5.4, Table 1 robot)",
        "",
        "The truth is Cosserat on the two-tube robot with precurvatures +5 % and 0.5 mm tracker "
        "noise. Both estimators and the known-weight model use the nominal robot, both at their "
        "defaults: the iekf learns the tracker noise and the force intensity from the log. Told the "
        "tracker's 0.29 mm per coordinate instead, its mean J_e is "
        + f"{np.mean([_percent(np.mean, r['methods'][TRACKER_NOISE_ONLY]['je']) for _, _, r in exp_rows]):.2f} % "
        + f"over these {len(exp_rows)} runs, against "
        + f"{np.mean([_percent(np.mean, r['methods']['iekf']['je']) for _, _, r in exp_rows]):.2f} % at the defaults. "
        "The first 15 samples of each path are skipped, as in the paper. J_e = |tip error| / robot length.",
        "",
        "| path | mass | J_e known weight, mean (%) | J_e kpcs, mean (%) | J_e iekf, mean (%) "
        "| ratio to known, kpcs / iekf | medians, known / kpcs / iekf (%) | known-weight PCS without "
        "equilibrium (samples) | no-equilibrium samples, kpcs / iekf | truth snaps at sample "
        "| smallest truth stability margin |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for p, m, r in exp_rows:
        k = r["je_known"]
        e = {meth: r["methods"][meth]["je"] for meth in METHODS}
        mk = _percent(np.mean, k)
        md.append(
            f"| {p} | {m} g | {mk:.2f} | {_percent(np.mean, e['kpcs']):.2f} | {_percent(np.mean, e['iekf']):.2f} "
            f"| {_percent(np.mean, e['kpcs']) / mk:.2f} / {_percent(np.mean, e['iekf']) / mk:.2f} "
            f"| {_percent(np.median, k):.2f} / {_percent(np.median, e['kpcs']):.2f} / "
            f"{_percent(np.median, e['iekf']):.2f} | {r['known_failures']} "
            f"| {r['methods']['kpcs']['no_equilibrium']} / {r['methods']['iekf']['no_equilibrium']} "
            f"| {', '.join(map(str, r['snaps'])) or 'none'} | {r['min_margin']:.3f} |"
        )
        for meth in METHODS:
            if r["methods"][meth]["stopped"]:
                notes.append(f"- path {p}, {m} g, {meth}: {r['methods'][meth]['stopped']}")
    md += notes
    return md


def _experiment_verdicts(exp_rows, masses, paths):
    """Per mass and method: does estimation halve J_e (the paper's Fig. 15 claim)?"""
    lines = []
    for m in masses:
        runs = [r for p, mm, r in exp_rows if mm == m]
        k = np.mean([_percent(np.mean, r["je_known"]) for r in runs])
        for meth in METHODS:
            done = [r for r in runs if not r["methods"][meth]["stopped"]]
            if not done:
                lines.append(f"- {m} g, {meth}: no run could start.")
                continue
            e = np.mean([_percent(np.mean, r["methods"][meth]["je"]) for r in done])
            verdict = (
                "halves it" if e <= 0.5 * k else ("reduces it, but not by half" if e < k else "does not reduce it")
            )
            lines.append(
                f"- {m} g, {meth} ({len(done)} of {len(paths)} paths ran to the end): known weight {k:.2f} %, "
                f"estimated force {e:.2f} % (mean of the path means): estimation {verdict}."
            )
    return [
        "",
        "Does estimation halve J_e (the paper's Fig. 15 claim: below half, about 1.5 % of the length)?",
        "",
    ] + lines


EXPERIMENT_NOTES = [
    "",
    "The means include each run's load transient after the 15 skipped samples: the estimators "
    "start force-free, 0.1-0.4 N (3-12 cm of tip deflection) away from the truth. A sample where "
    "no update step reached a PCS equilibrium holds the previous estimate and is counted in the "
    "no-equilibrium column; no run stops. The known-weight model is the nominal PCS "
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


def calibration_section(nominal, truth_robot, exp_rows, data, quick=False, eng=None):
    """Issue 12, item 6: calibrate the two-tube robot on a simulated unloaded sweep of the +5 %
    truth, then run the experiment analogue again with the calibrated robot. Returns the
    report.md lines."""
    from ctrforce import sweep

    count = 60 if quick else 200
    q = sweep.configurations(nominal, count, seed=12)
    log = sweep.simulate(truth_robot, q, noise_rms_3d=0.5e-3, seed=13)
    logs = [ctrforce.calibration.SweepLog.from_csv_text(log, "simulated sweep", nominal.tube_count, 1)]
    fit = ctrforce.calibrate(nominal, logs, fit=["precurvature", "stiffness", "torsion"], holdout=0.25, seed=14)
    again = run_experiments(
        eng or engine.Engine(workers=0), fit.robot, truth_robot, [(p, m) for p, m, _ in exp_rows], data, quick
    )
    rows = [(p, m, r, rc) for (p, m, r), rc in zip(exp_rows, again)]
    md = [
        "",
        "## The experiment analogue with a calibrated robot (issue 12)",
        "",
        f"`ctrforce.calibrate` fitted the nominal two-tube robot to an unloaded sweep of {count} random "
        "configurations of the same +5 % truth (Cosserat, 0.5 mm tracker noise, base frame), fitting "
        "precurvature, relative stiffness and torsion (the experiment's logs are in the base frame, so no "
        f"registration): {fit.configurations} configurations fitted, {len(q) - fit.configurations} held out, "
        f"{fit.seconds:.1f} s.",
        "",
    ] + _calibrated_parameters(fit, nominal, truth_robot)
    h = fit.holdout
    md += [
        "",
        f"Hold-out tip error: mean {h['before']['mean_mm']:.2f} mm (nominal) -> {h['after']['mean_mm']:.2f} mm "
        f"(calibrated), p90 {h['before']['p90_mm']:.2f} -> {h['after']['p90_mm']:.2f} mm; the noise alone gives "
        f"{0.5 * np.sqrt(8 / np.pi):.2f} mm.",
        "",
        "| path | mass | J_e known weight, nominal / calibrated (%) | J_e iekf, nominal / calibrated (%) "
        "| J_e kpcs, nominal / calibrated (%) | iekf force error, nominal / calibrated (% of the weight) |",
        "|---|---|---|---|---|---|",
    ]
    md += _calibrated_runs(rows)
    return md


def _calibrated_parameters(fit, nominal, truth_robot):
    """Table rows: each fitted parameter's truth, nominal and calibrated value."""
    md = []
    for i, t in enumerate(truth_robot.tubes):
        v, se = fit.parameter(f"precurvature_{i + 1}")
        md.append(
            f"| precurvature_{i + 1} (1/m) | {t.precurvature:.4f} | {nominal.tubes[i].precurvature:.4f} "
            f"| {v:.4f} +- {se:.4f} |"
        )
    for name in fit.names:
        if not name.startswith("precurvature"):
            v, se = fit.parameter(name)
            md.append(f"| {name} | 1 | 1 | {v:.4f} +- {se:.4f} |")
    return ["| parameter | truth | nominal | calibrated (+- 1 standard error) |", "|---|---|---|---|"] + md


def _calibrated_runs(rows):
    """Table rows and summary of the experiment analogue, nominal against calibrated robot;
    rows: (path, mass, nominal run, calibrated run)."""
    md, summary = [], {"known": [], "iekf": [], "force": []}
    for p, m, r, rc in rows:
        cells = [f"{_percent(np.mean, r['je_known']):.2f} / {_percent(np.mean, rc['je_known']):.2f}"]
        for meth in ("iekf", "kpcs"):
            cells.append(
                f"{_percent(np.mean, r['methods'][meth]['je']):.2f} / {_percent(np.mean, rc['methods'][meth]['je']):.2f}"
            )
        fe = [force_error(x, "iekf") for x in (r, rc)]
        cells.append(f"{fe[0]:.1f} / {fe[1]:.1f}")
        md.append(f"| {p} | {m} g | " + " | ".join(cells) + " |")
        summary["known"].append((_percent(np.mean, r["je_known"]), _percent(np.mean, rc["je_known"])))
        summary["iekf"].append(
            (_percent(np.mean, r["methods"]["iekf"]["je"]), _percent(np.mean, rc["methods"]["iekf"]["je"]))
        )
        summary["force"].append(fe)
    mean = {k: np.nanmean(np.array(v), axis=0) for k, v in summary.items()}
    light = [summary["known"][i] for i, (_, m, _, _) in enumerate(rows) if m == min(m for _, m, _, _ in rows)]
    light_median = np.nanmedian(np.array(light), axis=0)  # one path on another branch would dominate a mean
    light_mass = min(m for _, m, _, _ in rows)
    md += [
        "",
        "J_e = |tip error| / robot length, mean over each path after its first 15 samples, as above; the force error "
        "is the mean of |estimated - true force| / |true force| over the same samples. Over these "
        f"{len(rows)} runs the iekf's J_e goes from {mean['iekf'][0]:.2f} % to {mean['iekf'][1]:.2f} % and its force "
        f"error from {mean['force'][0]:.1f} % to {mean['force'][1]:.1f} % of the weight; the known-weight model's "
        f"J_e at {light_mass} g, median over the paths, goes from {light_median[0]:.2f} % to {light_median[1]:.2f} %. "
        "Calibration cuts the "
        "unloaded model's hold-out error to the noise and helps the known-weight model where the curvature error "
        "dominates (light loads). The estimators change little: they absorb the 5 % model error into the force, and "
        "their force error on these paths comes mostly from the start-up transient (they start force-free) and "
        "from the force directions the tip barely sees (paper sec. 5.5), not from the model error. At 40 g the "
        "known-weight model is often on another equilibrium branch than the truth, calibrated or not.",
        "",
    ]
    return md


def force_error(run, method, skip=15):
    """Mean |estimated - true force| / |true force| in % over a run's samples after `skip`."""
    f = np.asarray(run["methods"][method]["force"])[skip:]
    t = np.asarray(run["true_force"])[skip : skip + len(f)]
    return 100 * ctrforce.metrics.mean_relative_force_error(f, t) if len(f) else np.nan


DEFAULTS_STUDIES = (
    ("defaults_table2.toml", "Table 2 three-tube robot"),
    ("defaults_table1.toml", "Table 1 two-tube robot"),
)


def defaults_section(data, quick, both, eng):
    """Issue 25's defaults study (`studies/defaults_*.toml`): every method at its defaults, told
    nothing, against the targets; with `quick` a reduced grid of Table 2's. Returns the lines."""
    from .study import results, spec

    md = [
        "## At the defaults: the defaults study",
        "",
        "Tip forces of 5-400 mN (lateral, oblique), tracker noise 0-2 mm, the simulated robot's "
        "precurvatures or stiffnesses 0, 5 or 10 % above the given one, one and two sensors, constant, "
        "contact, turning and Wiener forces; every method at its defaults and told nothing "
        "(`ctrforce study --spec studies/defaults_table2.toml`; the docs' tutorial on design studies "
        "explains the columns)."
        + (
            " Reduced with `--quick`: one configuration and its two loads, 0.5 mm, "
            "constant forces, the exact robot and precurvatures +5 %."
            if quick
            else ""
        ),
        "",
    ]
    for file, title in DEFAULTS_STUDIES[: 2 if both and not quick else 1]:
        sp = spec.load_spec(data / "studies" / file)
        if quick:
            sp = dataclasses.replace(
                sp,
                configurations=sp.configurations[:1],
                draws=2,  # 5 and 50 mN
                noise_levels=[0.5e-3],
                profiles=["constant"],
                mismatch=[("none", 0.0), ("precurvature", 0.05)],
            )
        result = results.run_on(eng, sp)
        failed = sum(r["status"] != "ok" for r in result.runs)
        md += [f"### {title}", "", f"{len(result.runs)} runs, {failed} without a simulated equilibrium.", ""]
        md += results.targets_table(result)
    return md


if __name__ == "__main__":
    raise SystemExit(main())
