"""Tracking benchmark: Cosserat truth for a scenario, an estimator run, and its scores.

Scores (counted from sample 20 and outside the 10 samples after each onset or release):

- ``tip_error_pct``: mean |tip - true tip| / beta_1, %;
- ``force_error_pct``: mean |F - F_true| of the resultant over the RMS true force, %;
- ``lateral_error_of_force_pct``: mean |part of F - F_true perpendicular to the true tip tangent|
  over the RMS true force, % (the issue's "force error relative to the force ... its part
  perpendicular to the tip tangent");
- ``lateral_error_pct``: the same lateral error over the RMS lateral part of the true force, %
  (stricter where the force is nearly along the tangent: 17 deg off it in the contact scenario);
- ``settle_samples``: per onset, samples until the force error stays within 30 % of the contact
  force for 10 samples;
- ``left_after_release_pct``: per release, the mean |F| over samples 20-29 after it, over the
  contact force, % (a mean of ten: one sample is as noisy as the estimate);
- ``coverage``: per component, the fraction of samples whose 1-sigma bound holds the truth
  (methods with error bars).
"""

from __future__ import annotations

import numpy as np

import ctrforce

SKIP = 20
GUARD = 10


def _load_events(samples):
    """Sample indices of contact onsets and releases (where the true force switches)."""
    mags = np.array([np.linalg.norm(s.true_force) for s in samples])
    on = mags > 1e-12
    onsets = [k for k in range(1, len(on)) if on[k] and not on[k - 1]]
    releases = [k for k in range(1, len(on)) if on[k - 1] and not on[k]]
    return onsets, releases


def estimate(robot, scenario, samples, method="iekf", forces=None, orientations=True, shapes=0, line=0, **options):
    """Run the estimator over simulated samples (``Estimator.run``): a ``ctrforce.Trajectory``.
    ``orientations``: pass the sensor orientations when the scenario writes them; ``shapes``: keep
    the estimated backbones of the last ``shapes`` samples (-1: all); ``line``: a line load in that
    many basis functions (``--forces line:K``) instead of point forces, -1: one uniform patch
    (``--forces patch``)."""
    opt = ctrforce.ObserverOptions()
    opt.set_choice("method", method)  # InputError for a name other than iekf / kpcs
    for k, v in options.items():
        opt.set(k, v)  # the option table's rule, InputError naming the key
    if line < 0:
        est = ctrforce.Estimator.patch_load(robot, list(scenario.sensors), opt)
    elif line:
        est = ctrforce.Estimator.line_load(robot, line, list(scenario.sensors), opt)
    else:
        est = ctrforce.Estimator(robot, forces or [1.0], list(scenario.sensors), opt)
    log = ctrforce.simulated_tracker_log(samples, orientations=bool(orientations and scenario.orientations))
    return est.run(log, shapes=shapes)


def score(samples, trajectory, skip=SKIP):
    """Tracking figures of one run (issue targets, counted from sample SKIP and outside GUARD samples
    after each onset or release): tip_error_pct (% of beta_1), force_error_pct,
    lateral_error_of_force_pct (% of the RMS force), lateral_error_pct (% of the RMS lateral force),
    settle_samples per onset, left_after_release_pct per release, status counts and, for methods
    with error bars, coverage (fraction of samples whose 1-sigma bound holds the truth, x/y/z).
    """
    n = len(samples)
    onsets, releases = _load_events(samples)
    mask = np.zeros(n, bool)
    mask[skip:] = True
    for k in onsets + releases:
        mask[k : k + GUARD] = False
    m = ctrforce.metrics
    beta1 = np.array([s.q.beta[0] for s in samples])
    tip_err = m.tip_error(trajectory.tip, np.array([s.true_tip for s in samples]), beta1)
    F = trajectory.resultant_force
    Ft = np.array([s.true_force for s in samples])
    tangent = np.array([s.truth.tip_rotation[:, 2] for s in samples])
    lateral = m.lateral_force_error(F, Ft, tangent, mask)
    status = [str(st) for st in trajectory.status]
    out = {
        "tip_error_pct": 100 * float(np.mean(tip_err[mask])),
        "force_error_pct": 100 * m.force_error_of_rms_force(F, Ft, mask),
        "lateral_error_of_force_pct": 100 * lateral[0],
        "lateral_error_pct": 100 * lateral[1],
        "settle_samples": [m.settle_samples(F, Ft, k) for k in onsets],
        "left_after_release_pct": [100 * m.left_after_release(F, Ft, k) for k in releases],
        "status": {str(st): status.count(str(st)) for st in _statuses()},
    }
    if trajectory.error_bars:
        out["coverage"] = list(m.coverage(F, Ft, trajectory.resultant_force_std, mask))
    if trajectory.locations.shape[1] == 1:
        out.update(_location_scores(samples, trajectory, mask, trajectory.locations[:, 0], trajectory.location_std))
    elif len(trajectory.centroid):
        out.update(_location_scores(samples, trajectory, mask, trajectory.centroid, trajectory.centroid_std))
    return out


def _true_location(sample):
    """Arc length (m) of the loads' centroid at a sample (NaN without a load): a point contact's
    location, a distributed load's middle, weighted by the force magnitudes."""
    weights, where = [], []
    for s, force in sample.loads.point_forces:
        weights.append(np.linalg.norm(force))
        where.append(s)
    for s0, s1, w in sample.loads.distributed_forces:
        weights.append(np.linalg.norm(w) * (s1 - s0))
        where.append(0.5 * (s0 + s1))
    total = float(np.sum(weights)) if weights else 0.0
    return float(np.dot(weights, where) / total) if total > 0 else np.nan


def _location_scores(samples, trajectory, mask, where, band):
    """Where the load acts (one located force's s, or a line load's centroid: ``where`` (N,) with
    its 1-sigma ``band``): location_error_mm (median |s - s_true| over the scored samples with a
    load) and location_coverage (the fraction whose 1-sigma band holds s_true)."""
    s_true = np.array([_true_location(x) for x in samples])
    use = mask & np.isfinite(s_true)
    if not use.any():
        return {}
    err = np.abs(np.asarray(where) - s_true)[use]
    band = np.asarray(band).reshape(len(s_true), -1)[:, 0][use] if np.size(band) else np.zeros_like(err)
    return {"location_error_mm": 1e3 * float(np.median(err)), "location_coverage": float(np.mean(err <= band))}


def errors_along(shape_s, shape_p, truth, grid):
    """|estimated - true| backbone position (m) at arc lengths grid * beta_1 (grid: fractions)."""
    x = np.asarray(grid) * truth.s[-1]
    return np.linalg.norm(_at(shape_s, shape_p, x) - _at(truth.s, truth.positions, x), axis=1)


def _at(s, positions, x):
    """Positions (len(x), 3) on a sampled backbone at arc lengths x (linear interpolation)."""
    positions = np.asarray(positions)
    return np.stack([np.interp(x, s, positions[:, c]) for c in range(3)], axis=1)


def _statuses():
    return [ctrforce.SampleStatus.Ok, ctrforce.SampleStatus.Predicted, ctrforce.SampleStatus.NoEquilibrium]


def run(robot, scenario, method="iekf", forces=None, samples=None, orientations=True, **options):
    """Simulate (unless samples are given), estimate and score; adds us_per_sample (the median
    update time)."""
    samples = samples if samples is not None else ctrforce.simulate(robot, scenario)
    trajectory = estimate(robot, scenario, samples, method, forces, orientations, **options)
    out = score(samples, trajectory)
    out["us_per_sample"] = 1e6 * float(np.median(trajectory.update_seconds))
    return out


# (scenario, force locations: None = the tip, N = k/N for k = 1..N)
SCENARIOS = [
    ("tracking_contact", None),
    ("tracking_contact_noisy", None),
    ("tracking_turning", None),
    ("tracking_turning_noisy", None),
    ("tracking_wiener", None),
    ("tracking_wiener_noisy", None),
    ("tracking_moving_distributed_3", 3),
    ("tracking_moving_distributed_15", 15),
    ("tracking_point_contact", 3),
    ("tracking_point_contact_sliding", 3),
]
ORIENTATION_SCENARIO = "tracking_turning_6dof_noisy"

HEADER = [
    "| scenario | method | tip error (% beta_1) | force error (%) | lateral error (% of force / of lateral force) "
    "| settle (samples) "
    "| left after release (%) | 1-sigma coverage x/y/z | us/sample (median) |",
    "|---|---|---|---|---|---|---|---|---|",
]


def iekf_noise(scenario):
    """The iekf's noise options for a simulated log: its noise per coordinate / direction
    (position_noise 1e-5 m for a noise-free log)."""
    out = {"position_noise": scenario.noise_rms_3d / np.sqrt(3) if scenario.noise_rms_3d > 0 else 1e-5}
    if scenario.orientations:
        out["orientation_noise"] = max(scenario.orientation_noise_rms_3d, 1e-5) / np.sqrt(3)
    return out


def _row(name, label, r):
    cov = "/".join(f"{100 * c:.0f}" for c in r["coverage"]) if "coverage" in r else "-"
    settle = ", ".join(str(s) for s in r["settle_samples"]) or "-"
    left = ", ".join(f"{v:.1f}" for v in r["left_after_release_pct"]) or "-"
    return (
        f"| {name} | {label} | {r['tip_error_pct']:.3f} | {r['force_error_pct']:.1f} | "
        f"{r['lateral_error_of_force_pct']:.1f} / {r['lateral_error_pct']:.1f} | {settle} | {left} | {cov} | {r['us_per_sample']:.0f} |"
    )


def table(root, methods=("kpcs", "iekf"), scenarios=None, samples=None, engine=None):
    """Markdown table of both methods on the shipped tracking scenarios (``scenarios``: a subset
    of SCENARIOS, ``samples``: shortened runs). The iekf runs with the log's noise (iekf_noise);
    kpcs with its defaults (its position_noise is a weight, tuned at 1e-3). One task per scenario
    on ``engine`` (an ``engine.Engine``; default serial)."""
    from . import engine as engines

    items = [
        {"root": str(root), "name": name, "count": count, "methods": list(methods), "samples": samples}
        for name, count in scenarios or SCENARIOS
    ]
    rows = list(HEADER)
    for item, o in zip(items, (engine or engines.Engine(workers=0)).map(table_task, items)):
        if not o.ok:
            raise RuntimeError(f"tracking: {item['name']}: {o.error}")
        rows += o.value
    return "\n".join(rows)


def table_task(item):
    """The table rows of one scenario (an engine task)."""
    from pathlib import Path

    robot = ctrforce.load_robot(str(Path(item["root"]) / "robots" / "paper_table2.toml"))
    name, count = item["name"], item["count"]
    scenario = ctrforce.load_scenario(str(Path(item["root"]) / "scenarios" / f"{name}.toml"))
    if item["samples"]:
        scenario.samples = item["samples"]
    sim = ctrforce.simulate(robot, scenario)
    forces = [k / count for k in range(1, count + 1)] if count else None
    rows = []
    for method in item["methods"]:
        extra = iekf_noise(scenario) if method == "iekf" else {}
        rows.append(_row(name, method, run(robot, scenario, method, forces, samples=sim, **extra)))
    return rows


# Contacts at unknown points: (scenario, the fixed-location baseline's force count or None for
# the tip). The located estimator has one free contact (--forces free), at its defaults.
LOCATED_SCENARIOS = [
    ("tracking_point_contact", 3),
    ("tracking_line_load", 3),
    ("tracking_point_contact_sliding", 3),
    ("tracking_moving_distributed_3", 3),
    ("tracking_moving_distributed_15", 15),
]

LOCATED_HEADER = [
    "| scenario | estimator | tip error (% beta_1) | resultant error (%) | location error (mm, median) "
    "| location 1-sigma coverage | force 1-sigma coverage x/y/z | us/sample (median) |",
    "|---|---|---|---|---|---|---|---|",
]


def located_table(root, scenarios=None, samples=None):
    """Markdown table of the iekf at its defaults with one located contact (``--forces free``) and
    a line load (``--forces line``; its location is its centroid) against fixed locations (k/N and
    the tip) on LOCATED_SCENARIOS."""
    from pathlib import Path

    robot = ctrforce.load_robot(str(Path(root) / "robots" / "paper_table2.toml"))
    rows = list(LOCATED_HEADER)
    for name, count in scenarios or LOCATED_SCENARIOS:
        scenario = ctrforce.load_scenario(str(Path(root) / "scenarios" / f"{name}.toml"))
        if samples:
            scenario.samples = samples
        sim = ctrforce.simulate(robot, scenario)
        runs = [
            ("free (located)", [1.0], {"locate_forces": True}),
            ("line (located)", None, {"line": ctrforce._core._parse_force_locations("line", "--forces")[2]}),
            ("patch (located)", None, {"line": -1}),
            (f"fixed at k/{count}", [k / count for k in range(1, count + 1)], {}),
            ("fixed at the tip", [1.0], {}),
        ]
        for label, forces, extra in runs:
            r = run(robot, scenario, "iekf", forces, samples=sim, **extra)
            cov = "/".join(f"{100 * c:.0f}" for c in r["coverage"])
            loc = f"{r['location_error_mm']:.1f}" if "location_error_mm" in r else "-"
            lcov = f"{100 * r['location_coverage']:.0f} %" if "location_coverage" in r else "-"
            rows.append(
                f"| {name} | {label} | {r['tip_error_pct']:.3f} | {r['force_error_pct']:.1f} | {loc} | {lcov} "
                f"| {cov} | {r['us_per_sample']:.0f} |"
            )
    return "\n".join(rows)


def orientation_table(root, samples=None):
    """What a 6-DOF tip coil's axis adds: the iekf on ORIENTATION_SCENARIO with positions only
    and with positions + coil axis (kpcs uses positions only)."""
    from pathlib import Path

    robot = ctrforce.load_robot(str(Path(root) / "robots" / "paper_table2.toml"))
    scenario = ctrforce.load_scenario(str(Path(root) / "scenarios" / f"{ORIENTATION_SCENARIO}.toml"))
    if samples:
        scenario.samples = samples
    samples = ctrforce.simulate(robot, scenario)
    rows = list(HEADER)
    rows.append(_row(ORIENTATION_SCENARIO, "kpcs (positions)", run(robot, scenario, "kpcs", samples=samples)))
    for label, use in (("iekf, positions only", False), ("iekf, positions + coil axis", True)):
        r = run(robot, scenario, "iekf", samples=samples, orientations=use, **iekf_noise(scenario))
        rows.append(_row(ORIENTATION_SCENARIO, label, r))
    return "\n".join(rows)


if __name__ == "__main__":
    import sys

    # the shipped scenarios: the source tree's, or an installed package's (data_dir)
    root = sys.argv[1] if len(sys.argv) > 1 else ctrforce.data_dir()
    print(table(root))
    print()
    print(orientation_table(root))
    print()
    print(located_table(root))
