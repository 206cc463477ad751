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


@dataclasses.dataclass
class Configurations:
    """Configurations of a fit or a hold-out: the log's actuation (N, 2n), the measured points
    (N, NS, 3) in the log's frame and units, and the known tip forces (N entries, (3,) N or None)."""

    q: np.ndarray
    y: np.ndarray
    loads: list

    def __len__(self):
        return len(self.q)

    @staticmethod
    def of(logs, tubes, sensors):
        """The configurations of SweepLogs, in order (an all-zero known force is none)."""
        q = np.concatenate([lg.q for lg in logs]) if logs else np.zeros((0, 2 * tubes))
        y = np.concatenate([lg.positions for lg in logs]) if logs else np.zeros((0, sensors, 3))
        loads = []
        for lg in logs:
            for j in range(lg.count):
                f = None if lg.tip_force is None else lg.tip_force[j]
                loads.append(f if f is not None and np.any(f != 0) else None)
        return Configurations(q, y, loads)

    def rows(self, index):
        return Configurations(self.q[index], self.y[index], [self.loads[i] for i in index])


@dataclasses.dataclass
class Uncertainty:
    """The fitted parameters' covariance (over their names, in their units), from the SVD of the
    column-scaled Jacobian: weak directions are reported, the rest stays finite."""

    covariance: np.ndarray
    standard_errors: np.ndarray
    correlation: np.ndarray
    correlated: list  # (name, name, correlation) with |correlation| > CORRELATION_FLAG
    weak: list  # (direction, relative singular value)
    residual_variance: float  # per coordinate, m^2

    @staticmethod
    def of(J, r, names):
        dof = max(1, len(r) - len(names))
        s2 = float(r @ r) / dof
        cn = np.linalg.norm(J, axis=0)
        cn[cn == 0] = 1.0
        _, sv, Vt = np.linalg.svd(J / cn, full_matrices=False)
        tiny = sv < 1e-6 * sv[0]
        weak = []
        for i in np.where(tiny)[0]:
            v = Vt[i]
            top = np.argsort(-np.abs(v))[:3]
            weak.append((" + ".join(f"{v[j]:+.2f} {names[j]}" for j in top), float(sv[i] / sv[0])))
        inv = np.where(tiny, 0.0, 1.0 / np.where(tiny, 1.0, sv) ** 2)
        cov = (Vt.T * inv) @ Vt * s2 / np.outer(cn, cn)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        for i in np.where(tiny)[0]:
            se[np.abs(Vt[i]) > 0.1] = np.inf
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se, se)
        correlated = [
            (names[a], names[b], float(corr[a, b]))
            for a in range(len(names))
            for b in range(a + 1, len(names))
            if np.isfinite(corr[a, b]) and abs(corr[a, b]) > CORRELATION_FLAG
        ]
        return Uncertainty(cov, se, corr, correlated, weak, s2)


class CalibrationProblem:
    """The least-squares problem of a calibration. ``residual(x)``: the measured points in the
    base frame (through the registration at x, m) minus the Cosserat predictions plus the sensor
    offsets, (N * NS * 3,); ``jacobian(x)`` its derivative (registration and offset columns
    analytic, mechanical ones by forward differences of warm-started solves); ``uncertainty(x)``
    the covariance; ``calibrated(x)`` the robot and the tracker front end."""

    def __init__(self, robot, params, frame, fractions, data, say=None, t_start=None):
        self.robot, self.params, self.frame, self.fractions, self.data = robot, params, frame, list(fractions), data
        self.say = say or (lambda line: None)
        self.t_start = time.perf_counter() if t_start is None else t_start
        self.model = _Model(robot, params, frame, fractions, data.q, data.loads)
        self.mpu = frame.metres_per_unit
        ns = len(self.fractions)
        self.rot0 = np.asarray(frame.rotation, float)
        self.t0 = np.asarray(frame.translation, float)
        off = frame.sensor_offsets_m
        self.off0 = np.asarray(off, float).reshape(-1, 3) if len(off) else np.zeros((ns, 3))
        self.iterations = 0  # trust-region iterations (one Jacobian each)
        self.fitting = True
        self._cache = {}

    @property
    def residual_count(self):
        return 3 * len(self.fractions) * len(self.data)

    def start(self):
        return np.array([p.start for p in self.params])

    def bounds(self):
        return np.array([p.lower for p in self.params]), np.array([p.upper for p in self.params])

    def scale(self):
        return np.array([p.scale for p in self.params])

    def start_registration(self):
        """The point-based (Kabsch) fit of the nominal model to the data as the registration's
        start (what a lab does before any model calibration); solves the nominal model."""
        P, R = self.model.frames(self.start())
        if not any(p.kind == "registration" for p in self.params):
            return
        pred = P + np.einsum("nkij,kj->nki", R, self.off0)
        R_k, t_k = _kabsch(self.data.y.reshape(-1, 3) * self.mpu, pred.reshape(-1, 3))
        # The fitted rotation is Exp(w), w the rotation vector (base from tracker), from Kabsch's.
        self.rot0, self.t0, w0 = np.eye(3), t_k / self.mpu, _log_rotation(R_k)
        for p in self.params:
            if p.kind == "registration":
                p.start = float(w0[p.index]) if p.index < 3 else float(self.t0[p.index - 3])
                if p.index < 3:
                    p.lower, p.upper = p.start - math.pi, p.start + math.pi

    def unpack(self, x):
        """(rotation, translation, sensor offsets (NS, 3), rotation vector) at x."""
        rot, t, off = self.rot0, self.t0.copy(), self.off0.copy()
        w = np.zeros(3)  # with a fitted registration rot0 = I and Exp(w) is the rotation
        for p, v in zip(self.params, x):
            if p.kind == "registration":
                if p.index < 3:
                    w[p.index] = v
                else:
                    t[p.index - 3] = v
            elif p.kind == "sensor_offset":
                off[p.index // 3, p.index % 3] = v
        return _rotvec_matrix(w) @ rot, t, off, w

    def predict(self, x, P, R):
        return P + np.einsum("nkij,kj->nki", R, self.unpack(x)[2])

    def measured(self, x, y):
        rot, t, _, _ = self.unpack(x)
        return self.mpu * (y @ rot.T + t)

    def _frames(self, x):
        key = x.tobytes()
        if key not in self._cache:
            self._cache.clear()
            self._cache[key] = self.model.frames(x)
        return self._cache[key]

    def residual(self, x):
        P, R = self._frames(x)
        return (self.measured(x, self.data.y) - self.predict(x, P, R)).ravel()

    def jacobian(self, x):
        P, R = self._frames(x)
        rot, _, _, w = self.unpack(x)
        if self.fitting:  # one Jacobian per trust-region iteration; not the covariance's after the fit
            self.iterations += 1
            r0 = self.residual(x)
            self.say(
                f"iteration {self.iterations}: RMS {1e3 * math.sqrt(np.mean(r0**2) * 3):.3f} mm per point, "
                f"{self.model.solves} solves, {time.perf_counter() - self.t_start:.1f} s"
            )
        N, ns = len(self.data), len(self.fractions)
        J = np.zeros((self.residual_count, len(self.params)))
        ymeas = self.data.y @ rot.T  # R y, rows
        Jl = _left_jacobian(w)
        for c, p in enumerate(self.params):
            if p.mechanical:
                h = p.scale * 1e-3 if x[c] + p.scale * 1e-3 <= p.upper else -p.scale * 1e-3
                xh = x.copy()
                xh[c] += h
                J[:, c] = -(self.predict(x, *self.model.frames(xh)) - self.predict(x, P, R)).ravel() / h
            elif p.kind == "registration" and p.index < 3:  # d(mpu Exp(w) R0 y)/dw = -mpu [R y]x J_l(w)
                J[:, c] = (self.mpu * np.cross(Jl[:, p.index], ymeas)).ravel()
            elif p.kind == "registration":
                e = np.zeros(3)
                e[p.index - 3] = self.mpu
                J[:, c] = np.broadcast_to(e, (N, ns, 3)).ravel()
            elif p.kind == "sensor_offset":
                k, a = divmod(p.index, 3)
                blk = np.zeros((N, ns, 3))
                blk[:, k, :] = -R[:, k, :, a]
                J[:, c] = blk.ravel()
        self.model.frames(x)  # the forward differences moved the warm starts: put them back at x
        return J

    def uncertainty(self, x):
        self.fitting = False
        return Uncertainty.of(self.jacobian(x), self.residual(x), [p.name for p in self.params])

    def tip_errors(self, x, data=None):
        """|measured - predicted| of the tip (last) sensor per configuration, m, at x; `data`:
        other configurations (the hold-out), solved afresh."""
        tip = int(np.argmax(self.fractions))
        if data is None:
            d = self.residual(x).reshape(len(self.data), len(self.fractions), 3)
        else:
            if len(data) == 0:
                return None
            P, R = _Model(self.robot, self.params, self.frame, self.fractions, data.q, data.loads).frames(x)
            d = self.measured(x, data.y) - self.predict(x, P, R)
        return np.linalg.norm(d[:, tip, :], axis=1)

    def calibrated(self, x):
        """(Robot, TrackerFrame) at x."""
        robot, da, db = self.model.mechanical(x)
        rot, t, off, _ = self.unpack(x)
        fit_alpha = any(p.kind == "alpha_offset" for p in self.params) or len(self.frame.alpha_offset_rad)
        fit_beta = any(p.kind == "beta_offset" for p in self.params) or len(self.frame.beta_offset_m)
        zero = np.zeros(0)
        frame = _core.TrackerFrame(rot, t, self.frame.units, off, da if fit_alpha else zero, db if fit_beta else zero)
        return robot, frame


def _front_end(robot, tracker, units, sensors):
    """(Robot, start TrackerFrame, sensor fractions) from calibrate's arguments."""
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
    if len(frame.sensor_offsets_m) not in (0, len(fractions)):
        raise CalibrationError(
            f"tracker: {len(frame.sensor_offsets_m)} [[sensor]] offsets for {len(fractions)} sensor(s)"
        )
    return robot, frame, fractions


def _load_logs(items, tubes, sensors, say):
    out = []
    for item in items:
        lg = item if isinstance(item, SweepLog) else read_log(item, tubes, sensors)
        if lg.dropped:
            say(f"{lg.source}: {lg.dropped} row(s) with a missing position left out")
        out.append(lg)
    return out


def _split(train_logs, test_logs, holdout, seed, tubes, sensors):
    """(fit, hold-out) Configurations: the hold-out logs, or a random `holdout` fraction."""
    data = Configurations.of(train_logs, tubes, sensors)
    if test_logs:
        return data, Configurations.of(test_logs, tubes, sensors)
    if not 0.0 <= holdout < 1.0:
        raise CalibrationError(f"--holdout {holdout}: expected a fraction in [0, 1)")
    perm = np.random.default_rng(seed).permutation(len(data))
    k = int(round(holdout * len(data)))
    return data.rows(np.sort(perm[k:])), data.rows(np.sort(perm[:k]))


def _least_squares():
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise CalibrationError("ctrforce calibrate needs SciPy: pip install 'ctrforce[calibrate]' (or scipy)") from None
    return least_squares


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
    least_squares = _least_squares()
    robot, frame, fractions = _front_end(robot, tracker, units, sensors)
    n, ns = robot.tube_count, len(fractions)
    say = progress or (lambda line: None)
    train_logs = _load_logs(logs, n, ns, say)
    if not train_logs:
        raise CalibrationError("no logs: give at least one sweep log")
    test_logs = _load_logs(holdout_logs, n, ns, say)
    loaded = any(lg.tip_force is not None and np.any(lg.tip_force != 0) for lg in train_logs)
    names, unobservable = _parse_fit(list(fit) if fit is not None else list(DEFAULT_FIT), n, ns, loaded)
    for name, why in unobservable:
        say(f"not fitted: {name}: {why}")
    if not names:
        raise CalibrationError("--fit selects no identifiable parameter")
    params = _make_parameters(robot, names, frame, ns, bounds)
    train, test = _split(train_logs, test_logs, holdout, seed, n, ns)
    if len(train) == 0:
        raise CalibrationError("no configurations left to fit")
    m_res = 3 * ns * len(train)
    if m_res <= len(params):
        raise CalibrationError(
            f"{len(train)} configuration(s) give {m_res} residuals for {len(params)} parameters: too few"
        )
    say(f"calibrating {len(params)} parameters on {len(train)} configurations ({ns} sensor(s)); {len(test)} held out")
    problem = CalibrationProblem(robot, params, frame, fractions, train, say, t_start)
    problem.start_registration()
    say(
        f"start: {len(params)} parameters, {problem.model.solves} stable-branch solves in {time.perf_counter() - t_start:.1f} s"
    )
    x0 = problem.start()
    tip_start = problem.tip_errors(x0)
    sol = least_squares(
        problem.residual,
        x0,
        jac=problem.jacobian,
        bounds=problem.bounds(),
        method="trf",
        x_scale=problem.scale(),
        max_nfev=max_iterations,
        xtol=1e-8,
        ftol=1e-8,
        gtol=1e-8,
    )
    return _result(problem, sol, x0, tip_start, test, unobservable, [lg.source for lg in train_logs + test_logs])


def _result(problem, sol, x0, tip_start, test, unobservable, sources):
    """The CalibrationResult of a finished fit."""
    x = sol.x
    u = problem.uncertainty(x)
    holdout = {}
    if len(test):
        holdout = {"before": _stats_mm(problem.tip_errors(x0, test)), "after": _stats_mm(problem.tip_errors(x, test))}
    robot, frame = problem.calibrated(x)
    result = CalibrationResult(
        robot=robot,
        tracker=frame,
        names=[p.name for p in problem.params],
        values=x,
        start=x0,
        standard_errors=u.standard_errors,
        covariance=u.covariance,
        correlation=u.correlation,
        units=[p.unit for p in problem.params],
        correlated=u.correlated,
        unobservable=unobservable,
        weak=u.weak,
        train={"before": _stats_mm(tip_start), "after": _stats_mm(problem.tip_errors(x))},
        holdout=holdout,
        configurations=len(problem.data),
        noise_rms_mm=1e3 * math.sqrt(u.residual_variance),
        iterations=problem.iterations,
        solves=problem.model.solves,
        seconds=time.perf_counter() - problem.t_start,
        sources=sources,
    )
    problem.say(
        f"done: {problem.iterations} iterations, {problem.model.solves} solves, {result.seconds:.1f} s ({sol.message})"
    )
    return result


def _offsets_or_none(frame):
    off = np.asarray(frame.sensor_offsets_m)
    return off if len(off) else None
