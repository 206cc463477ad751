"""The Python commands of ``ctrforce``: ``calibrate``, ``sweep``, ``live``, ``replay``, ``view`` and ``study`` (the C++ CLI hands them here;
``python -m ctrforce calibrate ...`` is the same)."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import _core
from ._csv import write_text
from .calibration import KINDS, CalibrationError, calibrate


def _write(path, text):
    """Write text to a file or stdout ("-"), checked: an error names the file."""
    write_text(path, text, CalibrationError)


def _fractions(text, what):
    """Sensor or force locations as the C++ commands read them: 'tip', N (k/N) or 'f1,f2,..'."""
    return _core._parse_locations(text, what)


def _limits(text, n, what):
    """'lo:hi' (every tube) or 'lo:hi,lo:hi,..' (one per tube) -> (n, 2)."""
    parts = [p for p in text.split(",") if p.strip()]
    try:
        pairs = [tuple(float(v) for v in p.split(":")) for p in parts]
    except ValueError:
        raise CalibrationError(f"{what} '{text}': expected lo:hi or lo:hi,lo:hi,.. (one per tube)") from None
    if any(len(p) != 2 for p in pairs) or len(pairs) not in (1, n):
        raise CalibrationError(f"{what} '{text}': expected lo:hi or {n} of them (one per tube)")
    return np.array(pairs * n if len(pairs) == 1 else pairs)


def _bounds(items):
    out = {}
    for item in items or []:
        name, eq, rng = item.partition("=")
        lo, colon, hi = rng.partition(":")
        try:
            if not eq or not colon:
                raise ValueError
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise CalibrationError(f"--bound '{item}': expected name=lo:hi (units of the parameter)") from None
    return out


def _report_lines(r):
    lines = [
        f"ctrforce calibrate: {r.configurations} configurations, {len(r.names)} parameters, "
        f"{r.iterations} iterations, {r.solves} Cosserat solves, {r.seconds:.1f} s"
    ]
    lines.append(f"  {'parameter':<20} {'start':>14} {'fitted':>14} {'std error':>11}  unit")
    for n, s, v, e, u in zip(r.names, r.start, r.values, r.standard_errors, r.units):
        lines.append(f"  {n:<20} {s:>14.6g} {v:>14.6g} {e:>11.3g}  {u}")
    for a, b, c in r.correlated:
        lines.append(f"  correlated: {a} and {b} ({c:+.3f}): only their combination is well determined")
    for d, s in r.weak:
        lines.append(f"  unidentifiable combination (relative singular value {s:.1e}): {d}")
    if r.weak:
        lines.append(
            f"warning: these logs do not determine {len(r.weak)} combination(s) of the fitted parameters (standard "
            "error inf): drive a more varied sweep, or fit fewer parameters (--fit)"
        )
    for n, why in r.unobservable:
        lines.append(f"  not fitted: {n}: {why}")
    for part, stats in (("train", r.train), ("holdout", r.holdout)):
        if stats:
            b, a = stats["before"], stats["after"]
            lines.append(
                f"  {part} tip error (mm): mean {b['mean_mm']:.3f} -> {a['mean_mm']:.3f}, median "
                f"{b['median_mm']:.3f} -> {a['median_mm']:.3f}, p90 {b['p90_mm']:.3f} -> {a['p90_mm']:.3f}, "
                f"max {b['max_mm']:.3f} -> {a['max_mm']:.3f} ({a['count']} configurations)"
            )
    lines.append(f"  residual RMS per coordinate: {r.noise_rms_mm:.3f} mm")
    return lines


def _header(r, args):
    h = [
        f"calibrated by ctrforce calibrate {_core.__version__} from {args.robot}",
        f"logs: {', '.join(r.sources)} ({r.configurations} configurations fitted)",
    ]
    for n, v, e, u in zip(r.names, r.values, r.standard_errors, r.units):
        h.append(f"  {n} = {v:.8g} +- {e:.2g} {u}")
    for part, stats in (("train", r.train), ("holdout", r.holdout)):
        if stats:
            h.append(
                f"{part} tip error mean {stats['before']['mean_mm']:.3f} -> {stats['after']['mean_mm']:.3f} mm, "
                f"p90 {stats['before']['p90_mm']:.3f} -> {stats['after']['p90_mm']:.3f} mm"
            )
    return "\n".join(h)


def cmd_calibrate(args):
    """``ctrforce calibrate``: fit, print the report, write the robot, tracker and JSON files."""
    try:
        import scipy.optimize  # noqa: F401
    except ImportError:
        raise CalibrationError("ctrforce calibrate needs SciPy: pip install 'ctrforce[calibrate]' (or scipy)") from None
    robot = _core.load_robot(args.robot)
    sensors = _fractions(args.sensors, "--sensors") if args.sensors else None
    fit = [k for item in args.fit for k in item.split(",")] if args.fit else None
    if args.holdout and args.holdout_log:
        raise CalibrationError("give --holdout or --holdout-log, not both")
    quiet = args.quiet

    def say(line):
        if not quiet:
            print(line, file=sys.stderr, flush=True)

    r = calibrate(
        robot,
        args.log,
        fit=fit,
        tracker=args.tracker,
        units=args.units,
        sensors=sensors,
        holdout=args.holdout or 0.0,
        holdout_logs=args.holdout_log or (),
        bounds=_bounds(args.bound),
        seed=args.seed,
        progress=say,
        max_iterations=args.max_iterations,
    )
    for line in _report_lines(r):
        print(line, file=sys.stderr)
    header = _header(r, args)
    _write(args.out, _core.format_robot_toml(r.robot, header))
    if args.registration_out:
        _write(args.registration_out, _core.format_tracker_toml(r.tracker, header))
    if args.report:
        _write(args.report, json.dumps(r.to_json(), indent=2) + "\n")
    return 0


def cmd_sweep(args):
    """``ctrforce sweep``: write the configurations, or (--simulate) their simulated tracker log."""
    from . import sweep

    robot = _core.load_robot(args.robot)
    n = robot.tube_count
    alpha = _limits(args.alpha_range, n, "--alpha-range") if args.alpha_range else None
    beta = _limits(args.beta_range, n, "--beta-range") if args.beta_range else None
    q = sweep.configurations(robot, args.count, grid=args.grid, seed=args.seed, alpha_limits=alpha, beta_limits=beta)
    if not args.simulate:
        lines = ["t," + ",".join([f"alpha_{i}" for i in range(1, n + 1)] + [f"beta_{i}" for i in range(1, n + 1)])]
        lines += [f"{j * args.dt:.6g}," + ",".join(repr(float(v)) for v in row) for j, row in enumerate(q)]
        _write(args.out, "\n".join(lines) + "\n")
        print(f"ctrforce sweep: {len(q)} configurations (plan only; --simulate writes a tracker log)", file=sys.stderr)
        return 0
    truth = _core.load_robot(args.truth_robot) if args.truth_robot else robot
    tracker = _core.load_tracker(args.tracker) if args.tracker else None
    sensors = _fractions(args.sensors, "--sensors") if args.sensors else None
    force = None
    if args.tip_force:
        force = _core._parse_number_list(args.tip_force, "--tip-force (fx,fy,fz N)", 3)
    text = sweep.simulate(
        truth,
        q,
        sensors=sensors,
        tracker=tracker,
        noise_rms_3d=args.noise_rms_3d,
        seed=args.seed + 1,
        tip_force=force,
        dt=args.dt,
    )
    _write(args.out, text)
    print(f"ctrforce sweep: {len(q)} configurations simulated on {args.truth_robot or args.robot}", file=sys.stderr)
    return 0


def parser():
    """The argparse parser of the Python commands."""
    ap = argparse.ArgumentParser(prog="ctrforce", description="ctrforce Python commands")
    sub = ap.add_subparsers(dest="command", required=True)
    for add in (_add_calibrate, _add_sweep, _add_live, _add_replay, _add_study, _add_view):
        add(sub)
    return ap


def _add_calibrate(sub):
    """The `calibrate` command's parser."""
    c = sub.add_parser(
        "calibrate",
        help="fit tube parameters, tracker registration and sensor offsets to tracker logs",
        description="Fit a robot model to unloaded (or known-load) tracker sweeps: bounded least squares (SciPy, "
        "trust-region reflective) on the exact Cosserat model. Writes the calibrated robot file, the tracker file "
        "(registration, units, sensor offsets, encoder zeros) and a report with standard errors, correlated pairs "
        "and tip errors before and after.",
    )
    c.add_argument("--robot", required=True, help="nominal robot TOML")
    c.add_argument("--log", required=True, action="append", help="sweep log CSV (repeat for more logs)")
    c.add_argument(
        "--fit",
        action="append",
        help=f"parameters: comma-separated kinds ({', '.join(KINDS)}) or kind_i; default: "
        "precurvature, stiffness (relative), torsion, registration, sensor_offset",
    )
    c.add_argument("--out", required=True, help="calibrated robot TOML")
    c.add_argument("--registration-out", help="tracker file (TOML) with the fitted registration and offsets")
    c.add_argument("--tracker", help="start tracker file (units, registration guess, offsets); default identity")
    c.add_argument("--units", choices=("m", "mm"), help="unit of the logs' positions (default: the tracker file's, m)")
    c.add_argument("--sensors", help="sensor fractions f1,f2,.. (default: the robot file's [[sensor]] entries)")
    c.add_argument("--holdout", type=float, help="fraction of configurations kept out of the fit, e.g. 0.25")
    c.add_argument("--holdout-log", action="append", help="hold-out log CSV (instead of --holdout)")
    c.add_argument("--bound", action="append", help="name=lo:hi in the parameter's unit (repeat)")
    c.add_argument("--report", help="JSON report (parameters, standard errors, tip errors)")
    c.add_argument("--seed", type=int, default=0, help="seed of the hold-out split (default 0)")
    c.add_argument(
        "--max-iterations",
        type=int,
        default=50,
        help="at most this many residual evaluations, so at most this many iterations (default 50)",
    )
    c.add_argument("--quiet", action="store_true", help="no progress lines (the report is still printed)")
    c.set_defaults(run=cmd_calibrate, extra="calibrate")


def _add_sweep(sub):
    """The `sweep` command's parser."""
    s = sub.add_parser(
        "sweep",
        help="write an unloaded workspace sweep (a plan, or its simulated tracker log)",
        description="Configurations within the actuator limits, random or a grid. With --simulate, the tracker log a "
        "'true' robot (--truth-robot), tracker frame and sensor offsets (--tracker) would give, with noise.",
    )
    s.add_argument("--robot", required=True, help="robot TOML (limits, sensors)")
    s.add_argument("--count", type=int, default=200, help="configurations (default 200)")
    s.add_argument("--grid", action="store_true", help="a full grid (ceil(count^(1/2n)) values per actuator)")
    s.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    s.add_argument(
        "--alpha-range", help="lo:hi rad, or one per tube (default -pi:pi; a negative lo: --alpha-range=-1:1)"
    )
    s.add_argument("--beta-range", help="lo:hi m exterior length, or one per tube (default: the curved parts)")
    s.add_argument("--out", help="CSV (default stdout)")
    s.add_argument("--dt", type=float, default=0.1, help="time between configurations, s (default 0.1)")
    s.add_argument("--simulate", action="store_true", help="write a simulated tracker log instead of the plan")
    s.add_argument("--truth-robot", help="robot TOML of the truth (default --robot)")
    s.add_argument("--tracker", help="tracker file of the truth: frame, units, sensor offsets, encoder zeros")
    s.add_argument("--sensors", help="sensor fractions f1,f2,.. (default: the robot file's)")
    s.add_argument("--noise-rms-3d", type=float, default=0.0, help="tracker noise, m, 3-D RMS per sensor (default 0)")
    s.add_argument("--tip-force", help="known tip load fx,fy,fz N (base frame), written as load_f* columns")
    s.set_defaults(run=cmd_sweep, extra="calibrate")


def _add_live(sub):
    """The `live` command's parser."""
    lv = sub.add_parser(
        "live",
        help="estimate live from an OpenIGTLink tracker (PLUS), serve the estimates to OpenIGTLink clients (Slicer)",
        description="Connect to a tracker server (one TRANSFORM or POSITION per sensor and frame), pair each frame "
        "with the latest actuation (a STRING message, or CSV lines t,alpha..,beta.. on stdin), apply the tracker "
        "front end, estimate, write the estimates CSV (flushed per sample) and serve CtrTip, CtrForce<k>, "
        "CtrBackbone and CtrBaseToTracker (mm, base frame). Reconnects when a server goes away; Ctrl-C stops.",
    )
    lv.add_argument("--robot", required=True, help="robot TOML (calibrated)")
    lv.add_argument("--igtl", required=True, help="tracker server host:port (PLUS: 18944)")
    lv.add_argument("--tracker", help="tracker file (registration, units, sensor offsets, encoder zeros)")
    lv.add_argument("--sensors", help="sensor fractions f1,f2,.. (default: the robot file's)")
    lv.add_argument("--sensor-names", help="message names per sensor (default Sensor1ToTracker,Sensor2ToTracker,..)")
    lv.add_argument(
        "--forces", default="tip", help="force locations: tip | N | f1,f2,.. | free | free:K (located) (default tip)"
    )
    lv.add_argument("--method", choices=("iekf", "kpcs"), help="estimator (default iekf; overrides --config)")
    lv.add_argument("--config", help="estimator TOML (keys: ctrforce estimate --print-config)")
    lv.add_argument(
        "--actuation-name", default="Actuation", help="STRING message with the actuation (default Actuation)"
    )
    lv.add_argument("--actuation-igtl", help="host:port of a separate actuation server (default: the tracker's)")
    lv.add_argument("--actuation-stdin", action="store_true", help="read the actuation from stdin: t,alpha..,beta..")
    lv.add_argument("--stale", type=float, default=0.5, help="largest actuation age used, s (default 0.5)")
    lv.add_argument("--orientations", action="store_true", help="use the sensors' rotations (5/6-DOF coils)")
    lv.add_argument("--serve-port", type=int, help="serve the estimates on this port (0: any free port)")
    lv.add_argument("--serve-host", default="127.0.0.1", help="interface to serve on (default 127.0.0.1)")
    lv.add_argument("--out", help="estimates CSV (default stdout)")
    lv.add_argument("--latency-every", type=float, default=5.0, help="print the latency every S seconds (default 5)")
    lv.add_argument(
        "--warn-distance",
        type=float,
        default=5.0,
        help="warn when a sensor is farther than this from the estimated robot, in robot lengths (default 5; 0: off)",
    )
    lv.add_argument(
        "--warn-jump",
        type=float,
        default=0.5,
        help="warn when a sensor moves more than this between samples, in robot lengths (default 0.5; 0: off)",
    )
    lv.set_defaults(run=lambda a: _live().main(a), extra="live")


def _add_replay(sub):
    """The `replay` command's parser."""
    rp = sub.add_parser(
        "replay",
        help="serve a tracker log as a PLUS-like OpenIGTLink server (try live without hardware)",
        description="Per log row, at the log's time stamp: the actuation STRING, then one TRANSFORM per sensor "
        "(positions as written in the log; rotation from qw_k..qz_k or identity; a missing position is sent "
        "as TransformStatus = INVALID).",
    )
    rp.add_argument("--log", required=True, help="tracker log CSV")
    rp.add_argument("--igtl-port", type=int, required=True, help="port to serve on (PLUS uses 18944)")
    rp.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1)")
    rp.add_argument("--rate", type=float, default=40.0, help="samples per second (default 40; 0: no pause)")
    rp.add_argument("--sensor-names", help="message names per sensor (default Sensor1ToTracker,..)")
    rp.add_argument("--actuation-name", default="Actuation", help="STRING message name (default Actuation)")
    rp.add_argument("--no-actuation", action="store_true", help="send no actuation messages")
    rp.add_argument("--no-wait", action="store_true", help="start at once instead of at the first client")
    rp.add_argument("--loop", action="store_true", help="start over at the end (time keeps increasing)")
    rp.set_defaults(run=lambda a: _replay().main(a), extra="live")


def _add_study(sub):
    """The `study` command's parser."""
    st = sub.add_parser(
        "study",
        help="Monte Carlo accuracy and sensor-placement studies: simulate with Cosserat, estimate, score, on Dask",
        description="Run every combination of a study spec's configurations, load draws, sensor layouts, noise "
        "levels and seeds (Cosserat truth, then every estimator method on the same log) on a local Dask cluster or "
        "an existing scheduler. Writes runs.parquet, samples.parquet, summary.md, plots and, for a placement "
        "study, best_sensors.toml. Failed runs are rows with their error.",
    )
    st.add_argument("--spec", required=True, help="study spec TOML")
    st.add_argument("--out", required=True, help="output folder")
    st.add_argument(
        "--scheduler", help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)"
    )
    st.add_argument(
        "--workers",
        type=int,
        help="local cluster size, one single-threaded process each (default: one per CPU; 0: serial)",
    )
    st.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    st.set_defaults(run=lambda a: _study().main(a), extra="study")


def _add_view(sub):
    """The `view` command's parser."""
    vw = sub.add_parser(
        "view",
        help="3-D view of the estimated backbone, sensor points and force arrows, with force and tip-error plots",
        description="Rerun viewer: from a finished run (--log, --estimates, optionally --shapes) or live from "
        "ctrforce live (--igtl host:port of its --serve-port). --save writes a recording (.rrd, open it with "
        "'rerun FILE') instead of opening the viewer.",
    )
    vw.add_argument("--log", help="tracker log CSV of the run")
    vw.add_argument("--estimates", help="estimates CSV of the run (ctrforce estimate --out)")
    vw.add_argument("--shapes", help="estimated backbones (ctrforce estimate --shape-out)")
    vw.add_argument("--tracker", help="tracker file the log was estimated with")
    vw.add_argument("--forces", help="force locations f1,f2,.. (fractions of beta_1; default the tip)")
    vw.add_argument("--igtl", help="host:port of ctrforce live --serve-port: follow it live")
    vw.add_argument("--samples", type=int, help="live: stop after this many samples")
    vw.add_argument("--save", help="write a Rerun recording (.rrd) instead of opening the viewer")
    vw.add_argument("--force-scale", type=float, default=0.5, help="arrow length per force, m/N (default 0.5)")
    vw.set_defaults(run=lambda a: _view().main(a), extra="view")


def _study():
    from . import study

    return study


def _view():
    from . import view

    return view


def _live():
    from . import live

    return live


def _replay():
    from . import replay

    return replay


def main(argv=None):
    """Run one command; errors are one line on stderr and exit code 1."""
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except (CalibrationError, _core.InputError, _core.ConvergenceError, ValueError, OSError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except ImportError as e:  # an optional dependency of this command is not installed
        extra = args.extra  # the optional-dependency group of the command (pyproject.toml)
        package = (e.name or str(e)).split(".")[0]
        print(f"error: ctrforce {args.command} needs {package}: pip install 'ctrforce[{extra}]'", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"ctrforce {args.command}: interrupted", file=sys.stderr)
        return 130
