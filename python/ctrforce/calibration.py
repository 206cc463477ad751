"""Calibration of a concentric tube robot model from tracker sweeps (``ctrforce calibrate``).

The model is the exact Cosserat rod (``CosseratSolver``): what is fitted are physical
parameters, valid for every model the robot file feeds. Each configuration of the sweep is
solved once on its stable branch at the start, then followed by warm-started solves as the
parameters move. The fit is SciPy's bounded trust-region least squares (``least_squares``,
method ``trf``) on the tracked points in the base frame, with the registration and sensor-offset
columns of the Jacobian analytic and the mechanical ones by forward differences of the solves.

Parameters (``fit`` keys; a kind selects every identifiable member, ``kind_i`` one of them):

- ``precurvature_i`` (1/m) of tube i;
- ``stiffness_i``: factor on E_i. From unloaded logs only ratios between tubes are observable,
  so ``stiffness_1`` stays 1 unless a log has known loads (columns ``load_fx, load_fy, load_fz``);
- ``torsion``: factor on every G_i, i.e. on the torsional-to-bending ratios (Poisson ratio);
- ``alpha_offset_i`` (rad), ``beta_offset_i`` (m): encoder zeros (model = log + offset). With a
  fitted registration a common alpha offset is a rotation about the base z axis, so
  ``alpha_offset_1`` is the reference and is not fitted;
- ``registration``: base-from-tracker rotation (3) and translation (3, the log's units);
- ``sensor_offset_k``: tracked point k relative to its backbone point, innermost tube's
  material frame (3, m).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from . import _core

KINDS = ("precurvature", "stiffness", "torsion", "alpha_offset", "beta_offset", "registration", "sensor_offset")
DEFAULT_FIT = ("precurvature", "stiffness", "torsion", "registration", "sensor_offset")
CORRELATION_FLAG = 0.95  # |correlation| above this: the pair is (nearly) one combination


class CalibrationError(ValueError):
    """Bad calibration input (a log, a key, a bound); the message names the file, line or key."""


# --- logs ------------------------------------------------------------------------------------


@dataclasses.dataclass
class SweepLog:
    """Configurations as the tracker and the encoders wrote them."""

    source: str
    q: np.ndarray  # (N, 2n) alpha_1..n (rad), beta_1..n (m), the encoders' zeros
    positions: np.ndarray  # (N, NS, 3) the log's units, tracker frame
    tip_force: np.ndarray | None  # (N, 3) N, base frame, at beta_1 (known loads), or None
    lines: np.ndarray  # (N,) 1-based line numbers
    dropped: int = 0  # rows left out for a missing position (a tracker dropout)

    @property
    def count(self):
        """Number of configurations."""
        return len(self.q)

    @staticmethod
    def from_csv_text(text, source, tubes, sensors):
        """A log from CSV text (e.g. ``sweep.simulate``'s); `source` names it in errors."""
        return _sweep_log(lambda: _core.TrackerLog.parse(text, source, tubes, sensors))


def read_log(path, tubes, sensors):
    """A tracker log (the columns of ``ctrforce estimate``'s logs; ``load_fx, load_fy, load_fz``
    mark known tip loads). Rows with a missing position (a dropout) are left out and counted."""
    return _sweep_log(lambda: _core.TrackerLog.read(str(path), tubes, sensors))


def _sweep_log(read):
    """The configurations of the log that `read` returns (the C++ reader, its errors as
    CalibrationError): rows with a missing position (a dropout) left out and counted."""
    try:
        log = read()
    except _core.InputError as e:
        raise CalibrationError(str(e)) from None
    positions = log.positions
    keep = np.all(np.isfinite(positions), axis=(1, 2))
    if not keep.any():
        raise CalibrationError(f"{log.source}: no configurations (no complete rows)")
    return SweepLog(
        source=log.source,
        q=log.q[keep],
        positions=positions[keep],
        tip_force=None if log.loads is None else log.loads[keep],
        lines=np.asarray(log.lines)[keep],
        dropped=int(np.count_nonzero(~keep)),
    )


# --- parameters ------------------------------------------------------------------------------


@dataclasses.dataclass
class Parameter:
    """One fitted parameter: where it acts, its start, unit, bounds and typical change."""

    name: str
    kind: str
    index: int  # tube (0-based), sensor (0-based) or component
    start: float
    unit: str
    lower: float
    upper: float
    scale: float  # typical change, for the trust region
    mechanical: bool  # changes the solves


def _rotvec_matrix(w):
    th = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(th) / th * K + (1 - math.cos(th)) / th**2 * K @ K


def _left_jacobian(w):
    th = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-8:
        return np.eye(3) + 0.5 * K
    return np.eye(3) + (1 - math.cos(th)) / th**2 * K + (th - math.sin(th)) / th**3 * K @ K


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _kabsch(a, b):
    """R, t minimising sum |R a_i + t - b_i|^2 (rows)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    H = (a - ca).T @ (b - cb)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def _parse_fit(fit, tubes, sensors, loaded):
    """The parameter names a fit list selects, and the requested ones that are unobservable."""
    names, unobservable = [], []
    for key in fit:
        key = key.strip()
        if not key:
            continue
        kind, _, idx = key.rpartition("_") if key[-1].isdigit() else (key, "", "")
        if kind not in KINDS:
            raise CalibrationError(f"--fit: unknown key '{key}' (expected {', '.join(KINDS)}, or kind_i)")
        count = {"sensor_offset": sensors, "registration": 1, "torsion": 1}.get(kind, tubes)
        if idx:
            i = int(idx)
            if kind in ("registration", "torsion") or not 1 <= i <= count:
                raise CalibrationError(f"--fit: '{key}': no such {kind.replace('_', ' ')} (1..{count})")
            members = [i]
        else:
            members = list(range(1, count + 1))
        for i in members:
            name = kind if kind in ("registration", "torsion") else f"{kind}_{i}"
            if kind == "stiffness" and i == 1 and not loaded:
                if idx:
                    unobservable.append(
                        (
                            name,
                            "absolute bending stiffness is unobservable from unloaded logs (only the ratios "
                            "between tubes are): add a log with known loads (load_fx, load_fy, load_fz)",
                        )
                    )
                continue
            if kind == "stiffness" and tubes == 1 and not loaded:
                continue
            if kind == "alpha_offset" and i == 1 and "registration" in [k.strip() for k in fit]:
                if idx:
                    unobservable.append(
                        (
                            name,
                            "a common alpha offset of all tubes is a rotation of the registration about the base "
                            "z axis: alpha_offset_1 is the reference",
                        )
                    )
                continue
            if name not in names:
                names.append(name)
    return names, unobservable


def _make_parameters(robot, names, frame, sensors, bounds):
    """Parameter list in a fixed order, start values from the nominal robot and the start frame."""
    params = []
    tubes = robot.tubes
    mm = frame.metres_per_unit
    for name in names:
        kind, _, idx = name.rpartition("_") if name[-1].isdigit() else (name, "", "")
        i = int(idx) - 1 if idx else 0
        if kind == "precurvature":
            k0 = tubes[i].precurvature
            params.append(Parameter(name, kind, i, k0, "1/m", 0.5 * k0, 1.5 * k0, max(abs(k0), 1.0) * 0.05, True))
        elif kind == "stiffness":
            params.append(Parameter(name, kind, i, 1.0, "x E", 0.25, 4.0, 0.05, True))
        elif kind == "torsion":
            params.append(Parameter(name, kind, 0, 1.0, "x G", 0.25, 4.0, 0.05, True))
        elif kind == "alpha_offset":
            a0 = float(frame.alpha_offset_rad[i]) if len(frame.alpha_offset_rad) else 0.0
            params.append(Parameter(name, kind, i, a0, "rad", a0 - math.pi / 4, a0 + math.pi / 4, 0.01, True))
        elif kind == "beta_offset":
            b0 = float(frame.beta_offset_m[i]) if len(frame.beta_offset_m) else 0.0
            params.append(Parameter(name, kind, i, b0, "m", b0 - 0.01, b0 + 0.01, 1e-3, True))
        elif kind == "registration":
            for c, axis in enumerate("xyz"):
                params.append(Parameter(f"rotation_{axis}", kind, c, 0.0, "rad", -math.pi, math.pi, 0.01, False))
            for c, axis in enumerate("xyz"):
                t0 = float(frame.translation[c])
                params.append(
                    Parameter(
                        f"translation_{axis}",
                        kind,
                        3 + c,
                        t0,
                        "m" if mm == 1.0 else "mm",
                        -np.inf,
                        np.inf,
                        1e-3 / mm,
                        False,
                    )
                )
        elif kind == "sensor_offset":
            off = frame.sensor_offsets_m
            for c, axis in enumerate("xyz"):
                o0 = float(off[i, c]) if len(off) else 0.0
                params.append(Parameter(f"{name}_{axis}", kind, 3 * i + c, o0, "m", o0 - 0.02, o0 + 0.02, 1e-3, False))
    by_name = {p.name: p for p in params}
    for key, (lo, hi) in (bounds or {}).items():
        if key not in by_name:
            raise CalibrationError(f"--bound: '{key}' is not a fitted parameter (fitted: {', '.join(by_name)})")
        p = by_name[key]
        if not lo < hi:
            raise CalibrationError(f"--bound {key} = {lo}:{hi}: the lower bound must be below the upper one")
        if not lo <= p.start <= hi:
            raise CalibrationError(f"--bound {key} = {lo}:{hi} excludes the start {p.start:g} {p.unit}")
        p.lower, p.upper = lo, hi
    return params


# --- the model -------------------------------------------------------------------------------


def modified_robot(robot, precurvature=None, youngs_modulus=None, shear_modulus=None, name=None):
    """A copy of `robot` with per-tube values replaced: sequences of n (1/m, Pa, Pa), None keeps
    them; geometry and sensors are kept."""
    n = robot.tube_count
    k = precurvature if precurvature is not None else [t.precurvature for t in robot.tubes]
    E = youngs_modulus if youngs_modulus is not None else [t.youngs_modulus for t in robot.tubes]
    G = shear_modulus if shear_modulus is not None else [t.shear_modulus for t in robot.tubes]
    if not len(k) == len(E) == len(G) == n:
        raise CalibrationError(f"modified_robot: expected {n} values per quantity")
    tubes = [
        _core.Tube(t.outer_diameter, t.inner_diameter, t.straight_length, t.curved_length, E[i], G[i], k[i])
        for i, t in enumerate(robot.tubes)
    ]
    return _core.Robot(tubes, list(robot.sensor_fractions), robot.name if name is None else name)


class _Model:
    """Cosserat predictions of every tracked point for a parameter vector, warm-started."""

    def __init__(self, robot, params, frame, sensors, configs, loads, cosserat_options=None):
        self.robot, self.params, self.frame, self.sensors = robot, params, frame, list(sensors)
        self.configs, self.loads = configs, loads  # (N, 2n) log actuation; known tip forces or None
        self.n = robot.tube_count
        self.warm = [None] * len(configs)
        base = cosserat_options or _core.CosseratOptions()
        self.first = _core.CosseratOptions()
        self.track = _core.CosseratOptions()
        for o in (self.first, self.track):
            o.relative_tolerance, o.absolute_tolerance = 1e-10, 1e-12
            o.residual_tolerance = 1e-9
            o.output_spacing = base.output_spacing
        self.track.stability_check = False  # a warm start stays on the branch it was found on
        self.solves = 0

    def mechanical(self, x):
        """(robot, alpha offsets, beta offsets) at x."""
        n = self.n
        k = [t.precurvature for t in self.robot.tubes]
        E = [t.youngs_modulus for t in self.robot.tubes]
        G = [t.shear_modulus for t in self.robot.tubes]
        da = np.array(self.frame.alpha_offset_rad if len(self.frame.alpha_offset_rad) else np.zeros(n), float)
        db = np.array(self.frame.beta_offset_m if len(self.frame.beta_offset_m) else np.zeros(n), float)
        for p, v in zip(self.params, x):
            if p.kind == "precurvature":
                k[p.index] = v
            elif p.kind == "stiffness":
                # G follows E (the ratio G/E is the torsion parameter): a stiffer tube is stiffer in torsion too.
                E[p.index] *= v
                G[p.index] *= v
            elif p.kind == "torsion":
                G = [g * v for g in G]
            elif p.kind == "alpha_offset":
                da[p.index] = v
            elif p.kind == "beta_offset":
                db[p.index] = v
        robot = modified_robot(self.robot, precurvature=k, youngs_modulus=E, shear_modulus=G)
        return robot, da, db

    def frames(self, x, rows=None):
        """Sensor points (N, NS, 3) m and innermost-tube material frames (N, NS, 3, 3), base frame."""
        robot, da, db = self.mechanical(x)
        rows = range(len(self.configs)) if rows is None else rows
        first = _core.CosseratSolver(robot, self.first)
        track = _core.CosseratSolver(robot, self.track)
        P = np.empty((len(rows), len(self.sensors), 3))
        R = np.empty((len(rows), len(self.sensors), 3, 3))
        for r, j in enumerate(rows):
            qj = self.configs[j]
            q = _core.Actuation(qj[: self.n] + da, qj[self.n :] + db)
            q.validate(robot, "configuration")
            loads = _core.Loads() if self.loads[j] is None else _core.Loads.tip(self.loads[j], q)
            guess = self.warm[j]
            res = track.try_solve(q, loads, guess) if guess is not None else None
            if res is None or not res.converged():
                res = first.try_solve(q, loads)  # load continuation from zero, stable branch
            self.solves += 1
            if not res.converged():
                raise _core.ConvergenceError(f"configuration {j + 1}: no equilibrium ({res.message})")
            self.warm[j] = np.array(res.unknowns)
            P[r], R[r] = _core.tracked_points(res, q.beta[0], self.sensors)
        return P, R


def _log_rotation(R):
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    th = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return 0.5 * v if th < 1e-9 else th / (2 * math.sin(th)) * v


# --- the fit ---------------------------------------------------------------------------------


def _stats_mm(d):
    d = np.asarray(d) * 1e3
    return {
        "mean_mm": float(d.mean()),
        "median_mm": float(np.median(d)),
        "p90_mm": float(np.percentile(d, 90)),
        "max_mm": float(d.max()),
        "count": int(d.size),
    }


@dataclasses.dataclass
class CalibrationResult:
    """What ``calibrate`` found. ``covariance`` is over ``names`` (the fitted parameters, in
    their units: 1/m, factors, rad, the log's units for the translation, m for offsets)."""

    robot: object  # ctrforce.Robot, the calibrated robot
    tracker: object  # ctrforce.TrackerFrame, the calibrated front end
    names: list
    values: np.ndarray
    start: np.ndarray
    standard_errors: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    units: list
    correlated: list  # (name, name, correlation) with |correlation| > CORRELATION_FLAG
    unobservable: list  # (name, why): requested, not fitted
    weak: list  # (direction, singular value): nearly unidentifiable combinations of the fitted ones
    train: dict
    holdout: dict
    configurations: int
    noise_rms_mm: float  # residual RMS per coordinate after the fit
    iterations: int
    solves: int
    seconds: float
    sources: list

    def parameter(self, name):
        """(value, standard error) of a fitted parameter."""
        i = self.names.index(name)
        return self.values[i], self.standard_errors[i]

    def to_json(self):
        """The report as plain data (what --report writes)."""
        return {
            "parameters": {
                n: {"value": float(v), "start": float(s), "standard_error": _finite_or_none(e), "unit": u}
                for n, v, s, e, u in zip(self.names, self.values, self.start, self.standard_errors, self.units)
            },
            "correlated": [{"a": a, "b": b, "correlation": float(c)} for a, b, c in self.correlated],
            "unobservable": [{"parameter": n, "why": w} for n, w in self.unobservable],
            "weak_combinations": [{"direction": d, "singular_value": float(s)} for d, s in self.weak],
            "train": self.train,
            "holdout": self.holdout,
            "configurations": self.configurations,
            "residual_rms_mm": self.noise_rms_mm,
            "iterations": self.iterations,
            "solves": self.solves,
            "seconds": self.seconds,
            "logs": self.sources,
            "version": _core.__version__,
        }


def _finite_or_none(v):
    """JSON has no infinity: an undetermined standard error is null."""
    return float(v) if np.isfinite(v) else None


def calibrate(
    robot,
    logs,
    fit=None,
    tracker=None,
    units=None,
    sensors=None,
    holdout=0.0,
    holdout_logs=(),
    bounds=None,
    seed=0,
    progress=None,
    max_iterations=50,
):
    """Fit robot parameters, registration and sensor offsets to tracker sweeps.

    robot: nominal ``Robot`` (or a path); logs: paths or ``SweepLog``; fit: keys (module doc;
    default: everything identifiable); tracker: start ``TrackerFrame`` (or a path); units: the
    log's position units (default the tracker's, else m); sensors: fractions (default the robot
    file's); holdout: fraction of configurations kept out of the fit (or holdout_logs);
    bounds: {name: (lower, upper)} in the parameter's unit; progress: a callable taking a line;
    max_iterations: at most this many residual evaluations of the fit (SciPy's max_nfev), so at
    most this many trust-region iterations (the result's ``iterations``, one Jacobian each).
    """
    t_start = time.perf_counter()
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise CalibrationError("ctrforce calibrate needs SciPy: pip install 'ctrforce[calibrate]' (or scipy)") from None
    if isinstance(robot, str) or hasattr(robot, "__fspath__"):
        robot = _core.load_robot(str(robot))
    frame = tracker
    if isinstance(frame, str) or hasattr(frame, "__fspath__"):
        frame = _core.load_tracker(str(frame))
    if frame is None:
        frame = _core.TrackerFrame()
    if units is not None and units != frame.units:
        frame = _core.TrackerFrame(
            frame.rotation,
            frame.translation,
            units,
            _offsets_or_none(frame),
            frame.alpha_offset_rad,
            frame.beta_offset_m,
        )
    fractions = list(sensors) if sensors is not None else list(robot.sensor_fractions)
    if not fractions:
        raise CalibrationError(
            "no sensors: give sensors= (fractions of beta_1) or [[sensor]] entries in the robot file"
        )
    n, ns = robot.tube_count, len(fractions)
    if len(frame.sensor_offsets_m) not in (0, ns):
        raise CalibrationError(f"tracker: {len(frame.sensor_offsets_m)} [[sensor]] offsets for {ns} sensor(s)")
    say = progress or (lambda line: None)

    def load(items):
        out = []
        for item in items:
            lg = item if isinstance(item, SweepLog) else read_log(item, n, ns)
            if lg.dropped:
                say(f"{lg.source}: {lg.dropped} row(s) with a missing position left out")
            out.append(lg)
        return out

    train_logs = load(logs)
    if not train_logs:
        raise CalibrationError("no logs: give at least one sweep log")
    test_logs = load(holdout_logs)
    loaded = any(lg.tip_force is not None and np.any(lg.tip_force != 0) for lg in train_logs)
    names, unobservable = _parse_fit(list(fit) if fit is not None else list(DEFAULT_FIT), n, ns, loaded)
    for name, why in unobservable:
        say(f"not fitted: {name}: {why}")
    if not names:
        raise CalibrationError("--fit selects no identifiable parameter")
    params = _make_parameters(robot, names, frame, ns, bounds)

    def stack(lgs):
        q = np.concatenate([lg.q for lg in lgs]) if lgs else np.zeros((0, 2 * n))
        y = np.concatenate([lg.positions for lg in lgs]) if lgs else np.zeros((0, ns, 3))
        loads = []  # known tip force (3,) N per configuration, or None
        for lg in lgs:
            for j in range(lg.count):
                f = None if lg.tip_force is None else lg.tip_force[j]
                loads.append(f if f is not None and np.any(f != 0) else None)
        return q, y, loads

    q_all, y_all, loads_all = stack(train_logs)
    N = len(q_all)
    rng = np.random.default_rng(seed)
    if test_logs:
        train_rows = np.arange(N)
        q_test, y_test, loads_test = stack(test_logs)
    else:
        if not 0.0 <= holdout < 1.0:
            raise CalibrationError(f"--holdout {holdout}: expected a fraction in [0, 1)")
        perm = rng.permutation(N)
        k = int(round(holdout * N))
        test_rows, train_rows = np.sort(perm[:k]), np.sort(perm[k:])
        q_test, y_test, loads_test = q_all[test_rows], y_all[test_rows], [loads_all[i] for i in test_rows]
        q_all, y_all, loads_all = q_all[train_rows], y_all[train_rows], [loads_all[i] for i in train_rows]
    N = len(q_all)
    if N == 0:
        raise CalibrationError("no configurations left to fit")
    m_res = 3 * ns * N
    if m_res <= len(params):
        raise CalibrationError(f"{N} configuration(s) give {m_res} residuals for {len(params)} parameters: too few")
    say(f"calibrating {len(params)} parameters on {N} configurations ({ns} sensor(s)); {len(q_test)} held out")

    model = _Model(robot, params, frame, fractions, q_all, loads_all)
    mpu = frame.metres_per_unit
    x0 = np.array([p.start for p in params])
    lower = np.array([p.lower for p in params])
    upper = np.array([p.upper for p in params])
    scale = np.array([p.scale for p in params])
    fit_reg = any(p.kind == "registration" for p in params)
    rot0 = np.asarray(frame.rotation, float)
    t0 = np.asarray(frame.translation, float)
    off0 = (
        np.asarray(frame.sensor_offsets_m, float).reshape(-1, 3) if len(frame.sensor_offsets_m) else np.zeros((ns, 3))
    )

    # The start registration: the point-based (Kabsch) fit of the nominal model to the data,
    # which is what a lab does before any model calibration.
    P_nom, R_nom = model.frames(x0)
    if fit_reg:
        pred = P_nom + np.einsum("nkij,kj->nki", R_nom, off0)
        R_k, t_k = _kabsch(y_all.reshape(-1, 3) * mpu, pred.reshape(-1, 3))
        # The fitted rotation is Exp(w), w the rotation vector (base from tracker), from Kabsch's.
        rot0, t0, w0 = np.eye(3), t_k / mpu, _log_rotation(R_k)
        for p in params:
            if p.kind == "registration":
                p.start = float(w0[p.index]) if p.index < 3 else float(t0[p.index - 3])
                if p.index < 3:
                    p.lower, p.upper = p.start - math.pi, p.start + math.pi
        x0 = np.array([p.start for p in params])
    say(
        f"start: {len(params)} parameters, {model.solves} stable-branch solves in {time.perf_counter() - t_start:.1f} s"
    )

    def unpack(x):
        rot, t, off = rot0, t0.copy(), off0.copy()
        w = np.zeros(3)  # with a fitted registration rot0 = I and Exp(w) is the rotation
        for p, v in zip(params, x):
            if p.kind == "registration":
                if p.index < 3:
                    w[p.index] = v
                else:
                    t[p.index - 3] = v
            elif p.kind == "sensor_offset":
                off[p.index // 3, p.index % 3] = v
        return _rotvec_matrix(w) @ rot, t, off, w

    def predict(x, P, R):
        _, _, off, _ = unpack(x)
        return P + np.einsum("nkij,kj->nki", R, off)

    def measured(x, y):
        rot, t, _, _ = unpack(x)
        return mpu * (y @ rot.T + t)

    cache = {}

    def evaluate(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            P, R = model.frames(x)
            cache[key] = (P, R)
        return cache[key]

    def residual(x):
        P, R = evaluate(x)
        return (measured(x, y_all) - predict(x, P, R)).ravel()

    iteration, fitting = [0], [True]

    def jacobian(x):
        P, R = evaluate(x)
        rot, _, off, w = unpack(x)
        J = np.zeros((m_res, len(params)))
        r0 = residual(x)
        if fitting[0]:  # one Jacobian per trust-region iteration; not the covariance's after the fit
            iteration[0] += 1
            say(
                f"iteration {iteration[0]}: RMS {1e3 * math.sqrt(np.mean(r0**2) * 3):.3f} mm per point, "
                f"{model.solves} solves, {time.perf_counter() - t_start:.1f} s"
            )
        ymeas = y_all @ rot.T  # R y, rows
        Jl = _left_jacobian(w)
        for c, p in enumerate(params):
            if p.mechanical:
                h = p.scale * 1e-3
                if x[c] + h > p.upper:
                    h = -h
                xh = x.copy()
                xh[c] += h
                Ph, Rh = model.frames(xh)
                J[:, c] = -(predict(x, Ph, Rh) - predict(x, P, R)).ravel() / h
            elif p.kind == "registration" and p.index < 3:
                # d(mpu Exp(w) R0 y)/dw = -mpu [R y]x J_l(w)
                col = Jl[:, p.index]
                J[:, c] = (mpu * np.cross(col, ymeas)).ravel()
            elif p.kind == "registration":
                e = np.zeros(3)
                e[p.index - 3] = mpu
                J[:, c] = np.broadcast_to(e, (N, ns, 3)).ravel()
            elif p.kind == "sensor_offset":
                k, a = divmod(p.index, 3)
                blk = np.zeros((N, ns, 3))
                blk[:, k, :] = -R[:, k, :, a]
                J[:, c] = blk.ravel()
        # the forward differences moved the warm starts: put them back at x
        model.frames(x)
        return J

    r_start = residual(x0)
    sol = least_squares(
        residual,
        x0,
        jac=jacobian,
        bounds=(lower, upper),
        method="trf",
        x_scale=scale,
        max_nfev=max_iterations,
        xtol=1e-8,
        ftol=1e-8,
        gtol=1e-8,
    )
    x = sol.x
    fitting[0] = False
    J = jacobian(x)
    r = residual(x)
    dof = max(1, m_res - len(params))
    s2 = float(r @ r) / dof
    # Covariance by the SVD of the column-scaled Jacobian: the weak directions are reported, and
    # the pseudo-inverse keeps the rest of the covariance finite if one is singular.
    cn = np.linalg.norm(J, axis=0)
    cn[cn == 0] = 1.0
    U, sv, Vt = np.linalg.svd(J / cn, full_matrices=False)
    weak = []
    tiny = sv < 1e-6 * sv[0]
    for i in np.where(tiny)[0]:
        v = Vt[i]
        top = np.argsort(-np.abs(v))[:3]
        weak.append((" + ".join(f"{v[j]:+.2f} {params[j].name}" for j in top), float(sv[i] / sv[0])))
    inv = np.where(tiny, 0.0, 1.0 / np.where(tiny, 1.0, sv) ** 2)
    cov = (Vt.T * inv) @ Vt * s2 / np.outer(cn, cn)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    for i in np.where(tiny)[0]:
        for j in np.where(np.abs(Vt[i]) > 0.1)[0]:
            se[j] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    correlated = []
    for a in range(len(params)):
        for b in range(a + 1, len(params)):
            if np.isfinite(corr[a, b]) and abs(corr[a, b]) > CORRELATION_FLAG:
                correlated.append((params[a].name, params[b].name, float(corr[a, b])))

    # Tip (last sensor) errors before (nominal + start registration) and after, train and hold-out.
    tip = int(np.argmax(fractions))

    def tip_errors(xv, q, y, loads):
        if len(q) == 0:
            return None
        m = _Model(robot, params, frame, fractions, q, loads)
        P, R = m.frames(xv)
        d = measured(xv, y) - predict(xv, P, R)
        return np.linalg.norm(d[:, tip, :], axis=1)

    train = {
        "before": _stats_mm(np.linalg.norm(r_start.reshape(N, ns, 3)[:, tip, :], axis=1)),
        "after": _stats_mm(np.linalg.norm(r.reshape(N, ns, 3)[:, tip, :], axis=1)),
    }
    holdout_stats = {}
    if len(q_test):
        holdout_stats = {
            "before": _stats_mm(tip_errors(x0, q_test, y_test, loads_test)),
            "after": _stats_mm(tip_errors(x, q_test, y_test, loads_test)),
        }

    fitted_robot, da, db = model.mechanical(x)
    rot, t, off, _ = unpack(x)
    fit_alpha = any(p.kind == "alpha_offset" for p in params) or len(frame.alpha_offset_rad)
    fit_beta = any(p.kind == "beta_offset" for p in params) or len(frame.beta_offset_m)
    out_frame = _core.TrackerFrame(
        rot,
        t,
        frame.units,
        off,
        da if fit_alpha else np.zeros(0),
        db if fit_beta else np.zeros(0),
    )
    result = CalibrationResult(
        robot=fitted_robot,
        tracker=out_frame,
        names=[p.name for p in params],
        values=x,
        start=x0,
        standard_errors=se,
        covariance=cov,
        correlation=corr,
        units=[p.unit for p in params],
        correlated=correlated,
        unobservable=unobservable,
        weak=weak,
        train=train,
        holdout=holdout_stats,
        configurations=N,
        noise_rms_mm=1e3 * math.sqrt(s2),
        iterations=iteration[0],
        solves=model.solves,
        seconds=time.perf_counter() - t_start,
        sources=[lg.source for lg in train_logs + test_logs],
    )
    say(f"done: {iteration[0]} iterations, {model.solves} solves, {result.seconds:.1f} s ({sol.message})")
    return result


def _offsets_or_none(frame):
    off = np.asarray(frame.sensor_offsets_m)
    return off if len(off) else None
