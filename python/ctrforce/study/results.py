"""Running a study on an engine, its results as tables, the summary, and the files it writes."""

from __future__ import annotations

import dataclasses
import itertools
import math
import pathlib
import time

import numpy as np

import ctrforce

from .. import engine
from .._csv import write_text
from .plots import plots
from .spec import RANK_BY, Spec, StudyError, load_spec
from .tasks import SCORES, SHAPE_SAMPLES, _base_row, _failed, median_finite, run_task, tasks


@dataclasses.dataclass
class StudyResult:
    """A finished study: ``runs`` (a dict per run, by run id), ``samples`` (a dict per run and
    sample), where it ran and how long it took."""

    spec: Spec
    runs: list
    samples: list
    seconds: float
    where: str

    @property
    def failed(self):
        return [r for r in self.runs if r["status"] != "ok"]

    def ranking(self):
        """Layouts ranked by the spec's rank_by figure (median over the first method's successful
        runs; identifiability from the iekf runs): a list of dicts, best first."""
        first = self.spec.methods[0][0]
        iekf = [label for label, m, _ in self.spec.methods if m == "iekf"]
        out = []
        for layout in self.spec.layouts:
            key = ",".join(f"{f:g}" for f in layout)
            mine = [r for r in self.runs if r["layout"] == key]
            ok = [r for r in mine if r["status"] == "ok" and r["method"] == first]
            ident = [r["identifiability"] for r in mine if r["status"] == "ok" and r["method"] in iekf[:1]]
            out.append(
                {
                    "layout": layout,
                    "runs": len(ok),
                    "failed": sum(r["status"] != "ok" for r in mine),
                    "force_error_pct": median_finite([r["force_error_pct"] for r in ok]),
                    "shape_error_pct": median_finite([r["shape_error_pct"] for r in ok]),
                    "identifiability": median_finite(ident),
                }
            )
        col, _, sign = RANK_BY[self.spec.rank_by]
        out.sort(key=lambda r: (math.isnan(r[col]), sign * r[col] if not math.isnan(r[col]) else 0.0))
        for k, r in enumerate(out, start=1):
            r["rank"] = k
        return out

    def winner_toml(self):
        """The best layout as a robot-file [[sensor]] block, with a comment saying why."""
        best = self.ranking()[0]
        _, what, _ = RANK_BY[self.spec.rank_by]
        lines = [
            f'# ctrforce study "{self.spec.name}": best of {len(self.spec.layouts)} sensor layouts by {what}',
            f"# (method {self.spec.methods[0][0]}, {best['runs']} runs): force error {best['force_error_pct']:.2f} %, "
            f"shape error {best['shape_error_pct']:.3f} %, identifiability {best['identifiability']:.3g} 1/N.",
            "# Paste into the robot file in place of its [[sensor]] entries.",
        ]
        for f in best["layout"]:
            lines += ["[[sensor]]", f"fraction = {f!r}"]
        return "\n".join(lines) + "\n"


def run(spec, client=None, workers=None, scheduler=None, progress=False):
    """Run a study (a Spec or a spec path). ``client``: a ``distributed.Client`` to use;
    otherwise ``scheduler`` (an address) or a local cluster of ``workers`` processes (None: one
    per CPU; 0: serially in this process). Returns a StudyResult; failed runs are rows in it."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    with engine.Engine(workers=workers, scheduler=scheduler, client=client, progress=progress, label="study") as eng:
        return run_on(eng, spec)


def run_on(eng, spec):
    """Run a study (a Spec) on an open ``engine.Engine``; returns a StudyResult."""
    items = tasks(spec)
    t0 = time.perf_counter()
    where = eng.describe()
    outcomes = eng.map(run_task, items)
    runs, samples = [], []
    for task, o in zip(items, outcomes):
        if o.ok:
            runs += o.value["runs"]
            samples += o.value["samples"]
        else:  # the task itself broke (or its worker died): every run of it is recorded as failed
            base = _base_row(task)
            runs += [_failed(task, base, k, label, o.error) for k, (label, _, _) in enumerate(task["methods"])]
    runs.sort(key=lambda r: r["run"])
    return StudyResult(spec=spec, runs=runs, samples=samples, seconds=time.perf_counter() - t0, where=where)


RUN_COLUMNS = [
    "run",
    "task",
    "method",
    "status",
    "error",
    "configuration",
    "draw",
    "layout",
    "sensors",
    "noise_rms_3d_m",
    "noise_seed",
    "q",
    "load_type",
    "load_x",
    "load_y",
    "load_z",
    "load_magnitude",
    "profile",
    "load_s_begin",
    "load_s_end",
    "mismatch_parameter",
    "mismatch_level",
    "true_tip_x",
    "true_tip_y",
    "true_tip_z",
    "snaps",
    "floor_force_error_pct",
    *SCORES,
]
SAMPLE_COLUMNS = [
    "run",
    "sample",
    "t",
    "status",
    "fx",
    "fy",
    "fz",
    "std_fx",
    "std_fy",
    "std_fz",
    "true_fx",
    "true_fy",
    "true_fz",
    "tip_error_m",
    "identifiability",
]


def tables(result):
    """(runs, samples) as pyarrow Tables with the spec and the package version in the metadata."""
    import pyarrow as pa

    meta = {
        b"ctrforce.version": ctrforce.__version__.encode(),
        b"ctrforce.spec": result.spec.text.encode(),
        b"ctrforce.spec_source": result.spec.source.encode(),
        b"ctrforce.robot": result.spec.robot_toml.encode(),
    }
    out = []
    for rows, cols in ((result.runs, RUN_COLUMNS), (result.samples, SAMPLE_COLUMNS)):
        t = pa.table({c: [r[c] for r in rows] for c in cols})
        out.append(t.replace_schema_metadata(meta))
    return tuple(out)


def write(result, out):
    """Write runs.parquet, samples.parquet, summary.md, the plots and (placement) best_sensors.toml
    into folder ``out``. Returns the paths written. Every write is checked."""
    import pyarrow.parquet as pq

    out = pathlib.Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise StudyError(f"{out}: cannot create the output folder ({e.strerror})") from None
    written = []
    runs, samples = tables(result)
    for name, t in (("runs.parquet", runs), ("samples.parquet", samples)):
        path = out / name
        try:
            pq.write_table(t, path)
        except OSError as e:
            raise StudyError(f"{path}: write failed ({e})") from None
        written.append(path)
    written_plots = plots(result, out)
    written += written_plots
    text = summary(result, [p.name for p in written_plots])
    if result.spec.kind == "placement":
        written.append(_write_text(out / "best_sensors.toml", result.winner_toml()))
    written.append(_write_text(out / "summary.md", text))
    return written


def _write_text(path, text):
    return write_text(path, text, StudyError)


def _fmt(v, spec=".2f"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def summary(result, plots=()):
    """The study's Markdown summary: what ran, failures, accuracy per method/layout/noise, and the
    layout ranking (placement studies, or accuracy studies with several layouts)."""
    s = result.spec
    ok = [r for r in result.runs if r["status"] == "ok"]
    md = [
        f"# Study: {s.name} ({s.kind})",
        "",
        f"ctrforce {ctrforce.__version__}; spec `{s.source}`; robot `{s.robot_path}`.",
        f"{s.task_count} tasks, {s.run_count} runs: {len(s.configurations)} configurations x {s.draws} load draw(s) x "
        f"{len(s.layouts)} layout(s) x {len(s.noise_levels)} noise level(s) x {s.noise_seeds} seed(s) x "
        f"{len(s.profiles)} load profile(s) x {len(s.mismatch)} robot(s) simulated x "
        f"{len(s.methods)} method(s). Each run holds its configuration for {s.samples} samples "
        f"(dt {s.dt:g} s) under a {s.load_type} load, scored from sample {s.skip}.",
        f"Ran on {result.where} in {result.seconds:.1f} s. {len(ok)} runs ok, {len(result.failed)} failed.",
        "",
        "Figures per run: force error = mean |F - F_true| of the resultant over the RMS true force (%); lateral = "
        "its part perpendicular to the true tip tangent (%); tip error in % of beta_1; shape error = mean backbone "
        f"error over the last {SHAPE_SAMPLES} samples in % of beta_1; identifiability = median smallest singular "
        "value of the iekf's whitened force Jacobian (1/N: its inverse is the force standard deviation one sample "
        "gives along the least observable direction); coverage = fraction of samples whose 1-sigma bound holds the "
        "true force (x/y/z). Tables: medians over runs, 90th percentile in brackets.",
        "",
    ]
    md += _failed_table(result) + _accuracy_table(result) + _ranking_table(result)
    if len(s.mismatch) > 1 or len(s.profiles) > 1:
        md += _by_mismatch(result)
    if len(s.placements) > 1:
        md += _by_placement(result)
    md += [f"![{p}]({p})" for p in plots]
    return "\n".join(md) + "\n"


def _failed_table(result):
    """The first 20 failed runs with their errors."""
    md = []
    if result.failed:
        md += [
            "## Failed runs",
            "",
            "| run | configuration | layout | noise (mm) | method | error |",
            "|---|---|---|---|---|---|",
        ]
        for r in result.failed[:20]:
            md.append(
                f"| {r['run']} | {r['configuration']} | {r['layout']} | {1e3 * r['noise_rms_3d_m']:g} | {r['method']} | {r['error']} |"
            )
        if len(result.failed) > 20:
            md.append(f"| ... | {len(result.failed) - 20} more in runs.parquet (status = failed) | | | | |")
        md.append("")
    return md


def _accuracy_table(result):
    """Medians (90th percentiles) per method, layout and noise level."""
    s = result.spec
    md = []
    md += [
        "## Accuracy",
        "",
        "| method | layout | noise (mm) | runs ok / all | force error (%) | lateral (%) | tip error (%) "
        "| shape error (%) | identifiability (1/N) | coverage x/y/z |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, _, _ in s.methods:
        for layout in s.layouts:
            key = ",".join(f"{f:g}" for f in layout)
            for noise in s.noise_levels:
                group = [
                    r
                    for r in result.runs
                    if r["method"] == label and r["layout"] == key and r["noise_rms_3d_m"] == noise
                ]
                g = [r for r in group if r["status"] == "ok"]

                def mp(col, fmt=".2f", g=g):
                    v = np.array([r[col] for r in g], float)
                    v = v[np.isfinite(v)]
                    if not len(v):
                        return "-"
                    return f"{format(np.median(v), fmt)} ({format(np.percentile(v, 90), fmt)})"

                cov = "/".join(_fmt(100 * median_finite([r[f"coverage_{c}"] for r in g]), ".0f") for c in "xyz")
                md.append(
                    f"| {label} | {key} | {1e3 * noise:g} | {len(g)} / {len(group)} | {mp('force_error_pct', '.1f')} "
                    f"| {mp('lateral_error_pct', '.1f')} | {mp('tip_error_pct', '.3f')} | {mp('shape_error_pct', '.3f')} "
                    f"| {mp('identifiability', '.3g')} | {cov} |"
                )
    md.append("")
    return md


def _ranking_table(result):
    """The layouts ranked (with several layouts), and the winner's robot-file block (placement)."""
    s = result.spec
    md = []
    if len(s.layouts) > 1:
        _, what, _ = RANK_BY[s.rank_by]
        md += [
            f"## Sensor layouts ranked by {what}",
            "",
            f"Method {s.methods[0][0]}, pooled over configurations, loads, noise levels and seeds.",
            "",
            "| rank | layout (fractions of beta_1) | sensors | runs ok | failed | force error (%) | shape error (%) "
            "| identifiability (1/N) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in result.ranking():
            md.append(
                f"| {r['rank']} | {', '.join(f'{f:g}' for f in r['layout'])} | {len(r['layout'])} | {r['runs']} "
                f"| {r['failed']} | {_fmt(r['force_error_pct'])} | {_fmt(r['shape_error_pct'], '.3f')} "
                f"| {_fmt(r['identifiability'], '.3g')} |"
            )
        md.append("")
        if s.kind == "placement":
            md += [
                "Best layout, as a robot-file block (best_sensors.toml):",
                "",
                "```toml",
                result.winner_toml().rstrip(),
                "```",
                "",
            ]
    return md


# A run is identifiable when its iekf identifiability (1/N, median over the scored samples) times
# the load's magnitude (N) is at least this: one sample then fixes the force along its least
# observable direction to a third of its size or better.
IDENTIFIABLE = 3.0


def _identifiable(result):
    """Tasks whose iekf run (the first iekf method) is identifiable."""
    iekf = next((label for label, method, _ in result.spec.methods if method == "iekf"), None)
    return {
        r["task"]
        for r in result.runs
        if r["method"] == iekf and r["status"] == "ok" and r["identifiability"] * r["load_magnitude"] >= IDENTIFIABLE
    }


def _by_placement(result):
    """Per method and load placement: force error, and for located forces the location error and
    its band's coverage (medians, 90th percentile in brackets)."""
    s = result.spec

    def mp(g, col, fmt, scale=1.0):
        v = np.array([r[col] for r in g], float) * scale
        v = v[np.isfinite(v)]
        return f"{format(np.median(v), fmt)} ({format(np.percentile(v, 90), fmt)})" if len(v) else "-"

    md = [
        "## By load placement",
        "",
        "Where the load acts (fractions of beta_1). Location error: median |s - s_true| of a run's scored "
        'samples (methods that locate their force, forces = "free", and line loads, forces = "line": their '
        "centroid; s_true is the loads' centroid).",
        "",
        "| method | layout | load at | runs ok | force error (%) | location error (mm) | location coverage (%) |",
        "|---|---|---|---|---|---|---|",
    ]
    for (label, _, _), layout, (a, b) in itertools.product(s.methods, s.layouts, s.placements):
        key = ",".join(f"{f:g}" for f in layout)
        g = [
            r
            for r in result.runs
            if r["method"] == label
            and r["status"] == "ok"
            and r["layout"] == key
            and (r["load_s_begin"], r["load_s_end"]) == (a, b)
        ]
        where = f"{a:g}" if a == b else f"{a:g}-{b:g}"
        md.append(
            f"| {label} | {key} | {where} | {len(g)} | {mp(g, 'force_error_pct', '.1f')} | "
            f"{mp(g, 'location_error_mm', '.1f')} | {mp(g, 'location_coverage', '.0f', 100.0)} |"
        )
    md.append("")
    return md


def _by_mismatch(result):
    """Force error of the identifiable runs and coverage of all, per method, noise and mismatch;
    then per method the figures against issue 25's targets."""
    s, ident = result.spec, _identifiable(result)
    ok = [r for r in result.runs if r["status"] == "ok"]

    def stats(g):
        return _error_and_coverage(g, ident)

    md = [
        "## By model mismatch and load profile",
        "",
        f"Identifiable runs: the iekf's identifiability x the load magnitude >= {IDENTIFIABLE:g} "
        f"({len(ident)} of {s.task_count} tasks). Force error: median (90th percentile) over the identifiable "
        "runs; coverage: median over all runs ok.",
        "",
        "| method | noise (mm) | mismatch | runs ok | identifiable | force error (%) | coverage x/y/z (%) |"
        + (" model floor (%) |" if s.model_floor else ""),
        "|---|---|---|---|---|---|---|" + ("---|" if s.model_floor else ""),
    ]
    for label, _, _ in s.methods:
        for noise in s.noise_levels:
            for parameter, level in s.mismatch:
                g = [
                    r
                    for r in ok
                    if r["method"] == label
                    and r["noise_rms_3d_m"] == noise
                    and (r["mismatch_parameter"], r["mismatch_level"]) == (parameter, level)
                ]
                n, err, cov = stats(g)
                what = "none" if parameter == "none" else f"{parameter} +{100 * level:g} %"
                floor = f" {_floor(g, ident)[0]} |" if s.model_floor else ""
                md.append(f"| {label} | {1e3 * noise:g} | {what} | {len(g)} | {n} | {err} | {cov} |{floor}")
    return md + [""] + targets_table(result)


def _error_and_coverage(g, ident):
    """(identifiable runs, "median (p90)" force error over them, "x/y/z" median coverage of g)."""
    e = np.array([r["force_error_pct"] for r in g if r["task"] in ident], float)
    e = e[np.isfinite(e)]
    err = f"{np.median(e):.1f} ({np.percentile(e, 90):.1f})" if len(e) else "-"
    cov = "/".join(_fmt(100 * median_finite([r[f"coverage_{c}"] for r in g]), ".0f") for c in "xyz")
    return len(e), err, cov


def _median_p90(v):
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return f"{np.median(v):.1f} ({np.percentile(v, 90):.1f})" if len(v) else "-"


def _floor(g, ident):
    """("median (p90)" of the model floor, and of the force error above it) over g's identifiable runs."""
    mine = [r for r in g if r["task"] in ident]
    floor = [r["floor_force_error_pct"] for r in mine]
    return _median_p90(floor), _median_p90([r["force_error_pct"] - f for r, f in zip(mine, floor)])


def targets_table(result):
    """The study against issue 25's targets, per method (markdown lines): the force error of the
    identifiable runs with noise <= 1 mm and mismatch <= 5 %, the coverage of every run ok, and
    the force error per load profile."""
    s, ident = result.spec, _identifiable(result)
    ok = [r for r in result.runs if r["status"] == "ok"]

    def stats(g):
        return _error_and_coverage(g, ident)

    md = [
        "Against the targets: force error over the identifiable runs with noise <= 1 mm and mismatch <= 5 %; "
        "coverage over every run ok, mismatched included; then the force error per load profile (same runs).",
        "",
        "| method | runs | force error (%) | coverage x/y/z (%) | "
        + ("model floor (%) | above the floor (%) | " if s.model_floor else "")
        + " | ".join(s.profiles)
        + " |",
        "|---|---|---|---|" + ("---|---|" if s.model_floor else "") + "---|" * len(s.profiles),
    ]
    for label, _, _ in s.methods:
        mine = [r for r in ok if r["method"] == label]
        target = [r for r in mine if r["noise_rms_3d_m"] <= 1e-3 + 1e-12 and r["mismatch_level"] <= 0.05 + 1e-12]
        n, err, _ = stats(target)
        _, _, cov = stats(mine)
        per = [stats([r for r in target if r["profile"] == p])[1] for p in s.profiles]
        floor = " | ".join(_floor(target, ident)) + " | " if s.model_floor else ""
        md.append(f"| {label} | {n} | {err} | {cov} | {floor}" + " | ".join(per) + " |")
    if s.model_floor:
        md += [
            "",
            "Model floor: the force error of the given robot's own least-squares fit to the noise-free sensor "
            "positions (`ctrforce.study.floor`), what no estimator given that robot can beat; above the floor: a run's "
            "force error minus its floor.",
        ]
    return md + [""]


def main(args):
    """``ctrforce study``: run the spec, write the results, print where they are."""
    import sys

    import matplotlib  # noqa: F401 -- the extras, checked before any work: ctrforce[study]
    import pyarrow.parquet  # noqa: F401

    if args.workers != 0:
        import distributed  # noqa: F401

    spec = load_spec(args.spec)
    print(
        f"ctrforce study: {spec.name}: {spec.task_count} tasks, {spec.run_count} runs ({spec.kind})",
        file=sys.stderr,
    )
    result = run(spec, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)
    written = write(result, args.out)
    failed = result.failed
    print(
        f"ctrforce study: {len(result.runs) - len(failed)} runs ok, {len(failed)} failed, {result.seconds:.1f} s on "
        f"{result.where}; wrote {', '.join(p.name for p in written)} to {args.out}",
        file=sys.stderr,
    )
    if failed:
        print(f"ctrforce study: first failure: run {failed[0]['run']}: {failed[0]['error']}", file=sys.stderr)
    if result.runs and len(failed) == len(result.runs):
        raise StudyError(f"{spec.source}: every run failed (first: {failed[0]['error']})")
    return 0
