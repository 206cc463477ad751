"""``ctrforce live``: the estimator behind a tracker that speaks OpenIGTLink (PLUS Server), with
the estimates served to OpenIGTLink clients (3D Slicer) and written as ``ctrforce estimate``
writes them.

Input: the tracker server (one TRANSFORM or POSITION per sensor and frame, same timestamp) and
the actuation: a STRING message of the same or a second server, or CSV lines on stdin
(``t,alpha_1..,beta_1..``). Each tracker frame is paired with the latest actuation at or
before its timestamp; an actuation older than ``--stale`` seconds is not used (the frame is
counted and reported, not estimated). The tracker front end (``--tracker``: registration,
units, sensor offsets, encoder zeros) is applied as in ``ctrforce estimate``.

Output per estimate, to every client of ``--serve-port``, in the base frame and in mm (what
Slicer shows): TRANSFORM ``CtrTip`` (estimated tip and its frame), TRANSFORM ``CtrForce<k>``
(at force location k, z along the force; metadata ``ForceN`` = "fx fy fz" in N and
``ForceStdN``; a line load: ``CtrForce1``, its resultant at its centroid), POLYDATA ``CtrBackbone`` (the estimated backbone, one polyline) and TRANSFORM
``CtrBaseToTracker`` (the inverse registration, to place the robot in the tracker's scene).
"""

from __future__ import annotations

import bisect
import copy
import dataclasses
import math
import signal
import socket
import sys
import threading
import time

import numpy as np
import pyigtl

from . import _core, igtl


class LiveError(ValueError):
    """A live run cannot start (bad option or file)."""


class _Stop(Exception):
    pass


class Actuations:
    """Actuation readings by timestamp (thread-safe): the latest at or before a time."""

    def __init__(self, keep=10000):
        self.t, self.q, self.keep = [], [], keep
        self.lock = threading.Lock()

    def add(self, t, q):
        with self.lock:
            if self.t and t < self.t[-1]:
                i = bisect.bisect_right(self.t, t)
                self.t.insert(i, t)
                self.q.insert(i, q)
            else:
                self.t.append(t)
                self.q.append(q)
            if len(self.t) > self.keep:
                del self.t[: len(self.t) - self.keep]
                del self.q[: len(self.q) - self.keep]

    def at(self, t):
        """(timestamp, q) of the latest reading at or before t, or None."""
        with self.lock:
            i = bisect.bisect_right(self.t, t + 1e-9) - 1
            return (self.t[i], self.q[i]) if i >= 0 else None


class Frame:
    """The sensors' readings of one tracker timestamp."""

    def __init__(self, t, ns):
        self.t = t
        self.positions = np.full((ns, 3), math.nan)
        self.quaternions = np.full((ns, 4), math.nan)
        self.seen = np.zeros(ns, bool)
        self.received = time.perf_counter()


@dataclasses.dataclass
class LiveSettings:
    """What the live loop reads and serves (the options of ``ctrforce live``)."""

    sensors: list | None = None  # fractions of beta_1; None: the robot file's [[sensor]] entries
    forces: tuple = (1.0,)  # force locations, fractions of beta_1 (located: where they start)
    located: bool = False  # estimate the forces' arc lengths too (--forces free[:K])
    line: int = 0  # a line load in this many basis functions instead (--forces line[:K]); 0: none
    sensor_names: list | None = None  # message names per sensor; None: Sensor1ToTracker, ..
    actuation_name: str = "Actuation"  # the actuation STRING message
    actuation_address: tuple | None = None  # (host, port) of a separate actuation server
    actuation_stdin: bool = False  # the actuation as CSV lines t,alpha..,beta.. on stdin
    stale: float = 0.5  # largest actuation age used, s
    orientations: bool = False  # use the sensors' rotations (5/6-DOF coils)
    serve_port: int | None = None  # serve the estimates here (0: any free port; None: not at all)
    serve_host: str = "127.0.0.1"
    latency_every: float = 5.0  # print the latency every this many seconds
    warn_distance: float = 5.0  # implausible: a sensor this far from the estimated robot, robot lengths (0: off)
    warn_jump: float = 0.5  # implausible: a sensor moved this far between frames, robot lengths (0: off)


class Status:
    """Status lines to `say`, with warnings of one kind at most once per `every` seconds."""

    def __init__(self, say):
        self.say = say
        self._warned = {}

    def __call__(self, line):
        self.say(line)

    def warn(self, key, line, every=5.0):
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= every:
            self._warned[key] = now
            self.say(line)


class TrackerSource:
    """The input side: the tracker server's messages paired into frames (one timestamp, every
    sensor), the actuation from a STRING message, a second server or stdin. Calls `on_frame`
    with each finished Frame (on the tracker thread)."""

    def __init__(self, robot, tracker_address, names, st, status, stop, on_frame):
        self.robot, self.tracker_address, self.names = robot, tracker_address, names
        self.actuation_name, self.actuation_address = st.actuation_name, st.actuation_address
        self.actuation_stdin = st.actuation_stdin
        self.status, self._stop, self.on_frame = status, stop, on_frame
        self.actuations = Actuations()
        self._pending = None

    def _connect(self, address, what):
        """A connected socket, retrying with back-off until it works or the run stops."""
        delay = 0.1
        while not self._stop.is_set():
            try:
                s = socket.create_connection(address, timeout=2.0)
                s.settimeout(0.2)
                self.status(f"ctrforce live: connected to the {what} at {address[0]}:{address[1]}")
                return s
            except OSError as e:
                self.status.warn(
                    ("connect", what),
                    f"ctrforce live: {what} {address[0]}:{address[1]}: {e.strerror or e}; "
                    f"retrying (back-off up to 2 s)",
                )
                self._stop.wait(delay)
                delay = min(2.0, 2 * delay)
        raise _Stop()

    def stream(self, address, what, handle, idle=lambda: None, closed=lambda: None):
        """Read messages from one server until the run stops, reconnecting when it goes away.
        `idle` runs when nothing arrived for 0.2 s, `closed` after each connection ends."""
        while not self._stop.is_set():
            try:
                sock = self._connect(address, what)
            except _Stop:
                return
            try:
                self._read(sock, address, what, handle, idle)
            except (ConnectionError, OSError) as e:
                if not self._stop.is_set():
                    self.status(f"ctrforce live: {what} at {address[0]}:{address[1]}: {e}; reconnecting")
            finally:
                sock.close()
            closed()

    def _read(self, sock, address, what, handle, idle):
        while not self._stop.is_set():
            try:
                msg = igtl.read_message(sock, self._stop.is_set)
            except socket.timeout:
                idle()
                continue
            except igtl.Stopped:
                return  # Ctrl-C while a peer stalled mid-message
            except igtl.MalformedMessage as e:
                self.status(f"warning: {what}: malformed message skipped: {e}")
                continue
            if msg is None:
                self.status(
                    f"ctrforce live: the {what} at {address[0]}:{address[1]} closed the connection; reconnecting"
                )
                return
            handle(msg)

    def on_actuation(self, msg):
        if msg.message_type != "STRING" or msg.device_name != self.actuation_name:
            return
        try:
            q = igtl.parse_actuation(msg.string, self.robot.tube_count)
        except ValueError as e:
            self.status(f"warning: actuation message '{msg.device_name}' skipped: {e}")
            return
        self.actuations.add(msg.timestamp, q)

    def on_message(self, msg):
        if msg.message_type == "STRING":
            if self.actuation_address is None and not self.actuation_stdin:
                self.on_actuation(msg)
            return
        if msg.message_type not in ("TRANSFORM", "POSITION") or msg.device_name not in self.names:
            return
        k = self.names.index(msg.device_name)
        if self._pending is not None and abs(msg.timestamp - self._pending.t) > 1e-9:
            self.finish()
        if self._pending is None:
            self._pending = Frame(msg.timestamp, len(self.names))
        f = self._pending
        try:
            f.positions[k], f.quaternions[k] = igtl.reading(msg)
        except (ValueError, TypeError, IndexError) as e:
            self.status(f"warning: tracker message '{msg.device_name}' skipped: {e}")
            return
        f.seen[k] = True
        f.received = time.perf_counter()
        if f.seen.all():
            self.finish()

    def idle(self):
        # A frame whose other sensors never came (a dropped message) is not held forever.
        if self._pending is not None and time.perf_counter() - self._pending.received > 0.25:
            self.finish()

    def finish(self):
        """Hand on the frame being paired, if any."""
        f, self._pending = self._pending, None
        if f is not None:
            self.on_frame(f)

    def stdin_actuations(self):
        header, count = None, 0
        for line in sys.stdin:
            if self._stop.is_set():
                return
            line = line.strip()
            if not line:
                continue
            if header is None and line[0].isalpha():
                header = line
                continue
            try:
                v = [float(x) for x in line.split(",")]
                if len(v) != 1 + 2 * self.robot.tube_count:
                    raise ValueError(f"expected t and {2 * self.robot.tube_count} actuator values")
                self.actuations.add(v[0], np.array(v[1:]))
                count += 1
            except ValueError as e:
                self.status(f"warning: stdin actuation line skipped: {e}")
        # Said once stdin ends (the controller or the file behind it is done): the estimates go
        # on with the actuations read, which go stale after --stale.
        self.status(f"ctrforce live: actuation stdin ended after {count} samples")


class EstimatorStage:
    """A tracker frame and its actuation in, an estimate out: the tracker front end, the stale
    check and the EstimatorSession (ctrforce estimate's checks and warnings)."""

    def __init__(self, robot, frame, sensors, forces, options, pcs_options, st, status):
        self.robot, self.frame, self.status = robot, frame, status
        off = np.asarray(frame.sensor_offsets_m)
        if len(off) not in (0, len(sensors)):
            raise LiveError(f"tracker file: {len(off)} [[sensor]] offsets for {len(sensors)} sensor(s)")
        off = off if len(off) else None
        self.estimator = (
            _core.Estimator.line_load(robot, st.line, sensors, options, pcs_options, off)
            if st.line
            else _core.Estimator(robot, list(forces), sensors, options, pcs_options, off)
        )
        self.session = _core.EstimatorSession(self.estimator, "tracker", st.warn_distance, st.warn_jump)
        self.stale, self.orientations = st.stale, st.orientations
        self.frames = 0
        self.not_estimated = 0

    def estimate(self, f, actuation):
        """The estimate of frame `f` with the (timestamp, q) `actuation` (or None), or None with
        the reason said."""
        self.frames += 1
        a = actuation
        if a is None or f.t - a[0] > self.stale:
            self.not_estimated += 1
            why = "no actuation yet" if a is None else f"latest actuation {f.t - a[0]:.3f} s old (--stale {self.stale})"
            self.status.warn(
                "stale", f"warning: tracker frame at t = {f.t:.6f}: {why}: not estimated ({self.not_estimated} so far)"
            )
            return None
        n = self.robot.tube_count
        q = self.frame.actuation_to_model(_core.Actuation(a[1][:n], a[1][n:]))
        positions = np.asarray(self.frame.positions_to_base(f.positions))
        try:
            q.validate(self.robot, f"actuation at t = {a[0]:.6f}")
            quats = np.asarray(self.frame.orientations_to_base(f.quaternions)) if self.orientations else None
            e = self.session.step(f.t, q, positions, quats)
        except (_core.InputError, _core.ConvergenceError) as err:
            self.not_estimated += 1
            self.status(f"warning: tracker frame at t = {f.t:.6f}: {err}: not estimated")
            return None
        for w in self.session.warnings:  # once per sensor and kind
            self.status.warn(tuple(w.message.split()[:3]), f"warning: tracker frame at t = {f.t:.6f}: {w.message}")
        return e


class CsvSink:
    """The estimates CSV as ``ctrforce estimate`` writes it, flushed per estimate."""

    def __init__(self, out, forces, uncertainty, sensors, located=False, line=False):
        self.out, self.header = out, _core.estimate_csv_header(forces, uncertainty, sensors, located, line)

    def write(self, e, estimator):
        try:
            if self.header:
                self.out.write(self.header)
                self.header = None
            self.out.write(_core.estimate_csv_row(e))
            self.out.flush()
        except OSError as err:  # a full disk, a closed pipe: the run stops, it is not a tracker problem
            name = getattr(self.out, "name", "the estimates output")
            raise LiveError(f"{name}: write failed ({err.strerror or err})") from None


class IgtlSink:
    """The estimates served to OpenIGTLink clients (module doc): CtrTip, CtrForce<k>,
    CtrBackbone and CtrBaseToTracker, in mm and the base frame."""

    def __init__(self, server, frame, forces, uncertainty):
        self.server, self.frame, self.forces, self.uncertainty = server, frame, list(forces), uncertainty

    def write(self, e, estimator):
        shape = estimator.shape()
        mm = 1e3
        pts = np.asarray(shape.positions) * mm
        tip = np.eye(4)
        tip[:3, :3] = np.asarray(shape.rotations[-1])
        tip[:3, 3] = np.asarray(e.tip) * mm
        msgs = [pyigtl.TransformMessage(tip, timestamp=e.t, device_name="CtrTip")]
        s = np.asarray(shape.s)
        for k, (force, std, at) in enumerate(self._forces(e, s[-1])):
            m = np.eye(4)
            m[:3, :3] = _frame_along(force)
            m[:3, 3] = [np.interp(at, s, pts[:, c]) for c in range(3)]
            fm = pyigtl.TransformMessage(m, timestamp=e.t, device_name=f"CtrForce{k + 1}")
            fm.header_version = 2
            fm.metadata = {
                "ForceN": " ".join(f"{v:.6g}" for v in force),
                "ForceStdN": " ".join(f"{v:.6g}" for v in std),
            }
            msgs.append(fm)
        lines = np.concatenate([[len(pts)], np.arange(len(pts))]).astype(np.int32)
        msgs.append(
            pyigtl.PolyDataMessage(points=pts.astype(np.float32), lines=lines, timestamp=e.t, device_name="CtrBackbone")
        )
        reg = np.eye(4)
        R, t, u = np.asarray(self.frame.rotation), np.asarray(self.frame.translation), self.frame.metres_per_unit
        reg[:3, :3] = R.T  # tracker from base, in mm: p_tracker_mm = R^T (p_base_mm - 1000 u t)
        reg[:3, 3] = -R.T @ (t * u * mm)
        msgs.append(pyigtl.TransformMessage(reg, timestamp=e.t, device_name="CtrBaseToTracker"))
        self.server.send(*msgs)

    def _forces(self, e, length):
        """(force, 1-sigma, arc length) per served force: each force at its location (located:
        where estimated), or a line load's resultant at its centroid."""
        if e.line is not None:
            std = np.asarray(e.line.resultant_std) if self.uncertainty else np.zeros(3)
            return [(np.asarray(e.line.resultant), std, e.line.centroid)]
        forces = np.asarray(e.forces)
        stds = np.asarray(e.force_std) if self.uncertainty else np.zeros_like(forces)
        at = [e.locations[k] if len(e.locations) else f * length for k, f in enumerate(self.forces)]
        return list(zip(forces, stds, at))


class Live:
    """The live loop (module doc): a TrackerSource feeds an EstimatorStage, whose estimates go to
    the sinks (the estimates CSV `out`, a text file; the OpenIGTLink server of
    settings.serve_port). `tracker`: the front end (TrackerFrame); `options`, `pcs_options`: the
    estimator's; `say` takes status lines (stderr in the CLI)."""

    def __init__(
        self,
        robot,
        tracker_address,
        settings=None,
        *,
        tracker=None,
        options=None,
        pcs_options=None,
        out=None,
        say=print,
    ):
        st = settings or LiveSettings()
        self.frame = tracker or _core.TrackerFrame()
        self.sensors = list(st.sensors) if st.sensors is not None else list(robot.sensor_fractions)
        if not self.sensors:
            raise LiveError("no sensors: give --sensors f1,f2,.. or [[sensor]] entries in the robot file")
        ns = len(self.sensors)
        names = list(st.sensor_names) if st.sensor_names else [f"Sensor{k}ToTracker" for k in range(1, ns + 1)]
        if len(names) != ns:
            raise LiveError(f"--sensor-names: {len(names)} names for {ns} sensor(s)")
        options = copy.deepcopy(options) if options is not None else _core.ObserverOptions()  # not the caller's
        if st.located:
            options.set("locate_forces", True)
        self.status = Status(say)
        self._stop = threading.Event()
        self.stage = EstimatorStage(
            robot, self.frame, self.sensors, st.forces, options, pcs_options or _core.PcsOptions(), st, self.status
        )
        self.source = TrackerSource(robot, tracker_address, names, st, self.status, self._stop, self._on_frame)
        uncertainty = options.method == _core.EstimatorMethod.Iekf
        self.server = igtl.Server(st.serve_port, st.serve_host) if st.serve_port is not None else None
        count = st.line or len(st.forces)
        self.sinks = [CsvSink(out, count, uncertainty, ns, st.located, st.line > 0)] if out is not None else []
        if self.server is not None:
            self.sinks.append(IgtlSink(self.server, self.frame, st.forces, uncertainty))
        self.latency_every = st.latency_every
        self.estimates = 0
        self.latencies = []

    @property
    def frames(self):
        return self.stage.frames

    @property
    def not_estimated(self):
        return self.stage.not_estimated

    def _on_frame(self, f):
        e = self.stage.estimate(f, self.source.actuations.at(f.t))
        if e is None:
            return
        for sink in self.sinks:
            sink.write(e, self.stage.estimator)
        self.latencies.append(time.perf_counter() - f.received)
        self.estimates += 1

    def run(self):
        """Until stop() (or Ctrl-C in the CLI); returns the number of estimates."""
        src = self.source
        threads = []
        if src.actuation_address is not None:
            args = (src.actuation_address, "actuation server", src.on_actuation)
            threads.append(threading.Thread(target=src.stream, args=args, daemon=True))
        if src.actuation_stdin:
            threads.append(threading.Thread(target=src.stdin_actuations, daemon=True))
        threads.append(threading.Thread(target=self._report_latency, daemon=True))
        for th in threads:
            th.start()
        try:
            src.stream(self.source.tracker_address, "tracker server", src.on_message, src.idle, src.finish)
        finally:
            src.finish()
            self._stop.set()
            if self.server is not None:
                self.server.close()
        return self.estimates

    def stop(self):
        """End run() after the message being read (thread- and signal-safe)."""
        self._stop.set()

    def latency_ms(self):
        """(median, p99) message-in to estimate-out latency, ms (NaN before any estimate)."""
        if not self.latencies:
            return math.nan, math.nan
        a = 1e3 * np.asarray(self.latencies)
        return float(np.median(a)), float(np.percentile(a, 99))

    def _report_latency(self):
        shown = 0
        while not self._stop.wait(self.latency_every):
            if len(self.latencies) > shown:
                recent = 1e3 * np.asarray(self.latencies[shown:])
                shown = len(self.latencies)
                self.status(
                    f"ctrforce live: {self.estimates} estimates; latency (message in -> estimate out) median "
                    f"{np.median(recent):.2f} ms, p99 {np.percentile(recent, 99):.2f} ms over the last "
                    f"{len(recent)}"
                )


def _frame_along(f):
    """A rotation whose z axis is along f (identity for a zero force)."""
    n = np.linalg.norm(f)
    if not n > 0:
        return np.eye(3)
    z = f / n
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def main(args):
    """``ctrforce live`` (arguments from ctrforce.cli)."""
    robot = _core.load_robot(args.robot)
    frame = _core.load_tracker(args.tracker) if args.tracker else None
    options, pcs = (_core.ObserverOptions(), _core.PcsOptions())
    if args.config:
        with open(args.config) as f:
            options, pcs = _core.parse_observer_toml(f.read(), args.config)
    if args.method:
        options.method = {"iekf": _core.EstimatorMethod.Iekf, "kpcs": _core.EstimatorMethod.Kpcs}[args.method]
    tracker_address, settings = _settings(args)
    out = open(args.out, "w") if args.out not in (None, "-") else sys.stdout

    def say(line):
        print(line, file=sys.stderr, flush=True)

    live = Live(
        robot,
        tracker_address,
        settings,
        tracker=frame,
        options=options,
        pcs_options=pcs,
        out=out,
        say=say,
    )
    if live.server is not None:
        say(
            f"ctrforce live: serving estimates on {args.serve_host}:{live.server.port} (CtrTip, CtrForce<k>, "
            "CtrBackbone, CtrBaseToTracker)"
        )
    got = {}

    def stop(sig, _frame):
        got["sig"] = sig
        live.stop()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        live.run()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        try:
            out.flush()
            if out is not sys.stdout:
                out.close()
        except OSError as e:
            raise LiveError(f"{args.out or 'stdout'}: write failed ({e.strerror})") from None
    med, p99 = live.latency_ms()
    say(
        f"ctrforce live: {live.frames} tracker frames, {live.estimates} estimates, {live.not_estimated} not "
        f"estimated; latency median {med:.2f} ms, p99 {p99:.2f} ms"
    )
    return 128 + got["sig"] if "sig" in got else 0


def _settings(args):
    """(tracker address, LiveSettings) from the command line, errors naming the option."""
    sensors = _core._parse_locations(args.sensors, "--sensors") if args.sensors else None
    forces, located, line, patch = _core._parse_force_locations(args.forces or "tip", "--forces")
    if patch:
        raise LiveError(f"--forces {args.forces}: not in ctrforce live (tip, N, f1,f2,.., free[:K], line[:K])")
    for name, value in (("--warn-distance", args.warn_distance), ("--warn-jump", args.warn_jump)):
        if not value >= 0:
            raise LiveError(f"{name} {value:g}: must be >= 0 (0: off)")
    try:
        tracker_address = igtl.parse_address(args.igtl, "--igtl")
        actuation_address = igtl.parse_address(args.actuation_igtl, "--actuation-igtl") if args.actuation_igtl else None
    except ValueError as e:
        raise LiveError(str(e)) from None
    settings = LiveSettings(
        sensors=sensors,
        forces=forces,
        located=located,
        line=line,
        sensor_names=[s.strip() for s in args.sensor_names.split(",")] if args.sensor_names else None,
        actuation_name=args.actuation_name,
        actuation_address=actuation_address,
        actuation_stdin=args.actuation_stdin,
        stale=args.stale,
        orientations=args.orientations,
        serve_port=args.serve_port,
        serve_host=args.serve_host,
        latency_every=args.latency_every,
        warn_distance=args.warn_distance,
        warn_jump=args.warn_jump,
    )
    return tracker_address, settings
