"""The iekf and kpcs at their defaults on the paper's experiment setting (issue 25): the report's
experiment analogue (Table 1 two-tube robot, truth with precurvatures +5 %, 0.5 mm tracker
noise, the 12 hung-weight runs of Table 3), one line per run and a summary.

    PYTHONPATH=build/test/python .venv/bin/python benchmarks/experiment_analogue.py [--quick] \
        [--noise MM] [--iekf KEY=VALUE ...]

Per run and method: the force error (report.force_error: mean |F - F_true| / |F_true| over the
samples after the first 15, %), the mean J_e (tip error / robot length, %) against the
known-weight model's, and the 1-sigma coverage of each force component of the iekf (fraction
of those samples with |F_i - F_true,i| <= sigma_i) and the tracker noise it learned (last
sample, against the log's per coordinate). --quick: path 1, 20 g only; --noise: the tracker's
RMS 3-D noise in mm (default 0.5); --iekf: an iekf option other than its default (repeatable).
"""

import argparse
import pathlib

import numpy as np

import ctrforce
from ctrforce import report

ROOT = pathlib.Path(__file__).resolve().parents[1]


def coverage(run, method, skip=15):
    """Per force component, the fraction of samples after `skip` whose error is within 1 sigma."""
    m = run["methods"][method]
    f, s = np.asarray(m["force"]), np.asarray(m["force_sigma"])
    t = np.asarray(run["true_force"])[: len(f)]
    return np.mean(np.abs(f - t)[skip:] <= s[skip:], axis=0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--noise", type=float, default=0.5)
    ap.add_argument("--iekf", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    iekf = ctrforce._core.parse_observer_toml("\n".join(args.iekf), "--iekf")[0] if args.iekf else None
    robot = ctrforce.load_robot(str(ROOT / "robots" / "paper_table1.toml"))
    truth = report.perturbed(robot, 1.05)
    runs = [(1, 20)] if args.quick else [(p, m) for p in (1, 2, 3, 4) for m in (10, 20, 40)]
    rows = []
    for p, m in runs:
        sc = report.experiment_scenario(ROOT, p, m, False)
        sc.noise_rms_3d = 1e-3 * args.noise
        r = report.run_experiment(robot, sc, truth, iekf_options=iekf)
        learned = 1e3 * r["methods"]["iekf"]["position_noise"][-1]
        known = 100 * float(np.nanmean(r["je_known"]))
        err = {k: report.force_error(r, k) for k in ("iekf", "kpcs")}
        je = {k: 100 * float(np.mean(r["methods"][k]["je"])) for k in ("iekf", "kpcs")}
        cov = coverage(r, "iekf")
        rows.append((err["iekf"], je["iekf"] < known, cov))
        print(
            f"path {p} {m:2d} g: force error iekf {err['iekf']:5.2f} % kpcs {err['kpcs']:5.2f} % | "
            f"J_e known {known:.2f} % iekf {je['iekf']:.2f} % kpcs {je['kpcs']:.2f} % | "
            f"iekf coverage {np.array2string(cov, precision=2)} | noise {learned:.3f} mm "
            f"(log {args.noise / np.sqrt(3):.3f})",
            flush=True,
        )
    errs = np.array([r[0] for r in rows])
    covs = np.array([r[2] for r in rows])
    print(
        f"iekf: force error median {np.median(errs):.2f} %, max {errs.max():.2f} %; "
        f"J_e below the known weight's in {sum(r[1] for r in rows)} of {len(rows)}; "
        f"coverage per component, median {np.array2string(np.median(covs, axis=0), precision=2)}"
    )


if __name__ == "__main__":
    main()
