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
``ForceStdN``), POLYDATA ``CtrBackbone`` (the estimated backbone, one polyline) and TRANSFORM
``CtrBaseToTracker`` (the inverse registration, to place the robot in the tracker's scene).
"""

from __future__ import annotations

import bisect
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
    forces: tuple = (1.0,)  # force locations, fractions of beta_1
    sensor_names: list | None = None  # message names per sensor; None: Sensor1ToTracker, ..
    actuation_name: str = "Actuation"  # the actuation STRING message
    actuation_address: tuple | None = None  # (host, port) of a separate actuation server
    actuation_stdin: bool = False  # the actuation as CSV lines t,alpha..,beta.. on stdin
    stale: float = 0.5  # largest actuation age used, s
    orientations: bool = False  # use the sensors' rotations (5/6-DOF coils)
    serve_port: int | None = None  # serve the estimates here (0: any free port; None: not at all)
    serve_host: str = "127.0.0.1"
    latency_every: float = 5.0  # print the latency every this many seconds


class Live:
    """The live loop; see the module doc. `tracker`: the front end (TrackerFrame); `options`,
    `pcs_options`: the estimator's; `plausibility`: the implausible-measurement checks; `out`:
    the estimates CSV (a text file); `say` takes status lines (stderr in the CLI)."""

    def __init__(
        self,
        robot,
        tracker_address,
        settings=None,
        *,
        tracker=None,
        options=None,
        pcs_options=None,
        plausibility=None,
        out=None,
        say=print,
    ):
        st = settings or LiveSettings()
        sensors, forces, sensor_names = st.sensors, st.forces, st.sensor_names
        self.robot = robot
        self.frame = tracker or _core.TrackerFrame()
        self.sensors = list(sensors) if sensors is not None else list(robot.sensor_fractions)
        if not self.sensors:
            raise LiveError("no sensors: give --sensors f1,f2,.. or [[sensor]] entries in the robot file")
        ns = len(self.sensors)
        self.names = list(sensor_names) if sensor_names else [f"Sensor{k}ToTracker" for k in range(1, ns + 1)]
        if len(self.names) != ns:
            raise LiveError(f"--sensor-names: {len(self.names)} names for {ns} sensor(s)")
        off = np.asarray(self.frame.sensor_offsets_m)
        if len(off) not in (0, ns):
            raise LiveError(f"tracker file: {len(off)} [[sensor]] offsets for {ns} sensor(s)")
        options = options or _core.ObserverOptions()
        pcs_options = pcs_options or _core.PcsOptions()
        self.estimator = _core.Estimator(
            robot, list(forces), self.sensors, options, pcs_options, off if len(off) else None
        )
        self.forces = list(forces)
        self.uncertainty = options.method == _core.EstimatorMethod.Iekf
        self.tracker_address = tracker_address
        self.actuation_name = st.actuation_name
        self.actuation_address = st.actuation_address
        self.actuation_stdin = st.actuation_stdin
        self.stale = st.stale
        self.orientations = st.orientations
        self.actuations = Actuations()
        self.say = say
        self.plausibility = plausibility or _core.PlausibilityCheck()  # ctrforce estimate's warnings
        self.out = out
        self.latency_every = st.latency_every
        self.server = igtl.Server(st.serve_port, st.serve_host) if st.serve_port is not None else None
        self.estimates = 0
        self.frames = 0
        self.not_estimated = 0
        self.latencies = []
        self._pending = None
        self._stop = threading.Event()
        self._threads = []
        self._warned = {}

    # --- input ---------------------------------------------------------------------------

    def _warn(self, key, line, every=5.0):
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= every:
            self._warned[key] = now
            self.say(line)

    def _connect(self, address, what):
        """A connected socket, retrying with back-off until it works or the run stops."""
        delay = 0.1
        while not self._stop.is_set():
            try:
                s = socket.create_connection(address, timeout=2.0)
                s.settimeout(0.2)
                self.say(f"ctrforce live: connected to the {what} at {address[0]}:{address[1]}")
                return s
            except OSError as e:
                self._warn(
                    ("connect", what),
                    f"ctrforce live: {what} {address[0]}:{address[1]}: {e.strerror or e}; "
                    f"retrying (back-off up to 2 s)",
                )
                self._stop.wait(delay)
                delay = min(2.0, 2 * delay)
        raise _Stop()

    def _stream(self, address, what, handle, idle=lambda: None, closed=lambda: None):
        """Read messages from one server until the run stops, reconnecting when it goes away.
        `idle` runs when nothing arrived for 0.2 s, `closed` after each connection ends."""
        while not self._stop.is_set():
            try:
                sock = self._connect(address, what)
            except _Stop:
                return
            try:
                while not self._stop.is_set():
                    try:
                        msg = igtl.read_message(sock, self._stop.is_set)
                    except socket.timeout:
                        idle()
                        continue
                    except igtl.Stopped:
                        break  # Ctrl-C while a peer stalled mid-message
                    except igtl.MalformedMessage as e:
                        self.say(f"warning: {what}: malformed message skipped: {e}")
                        continue
                    if msg is None:
                        self.say(
                            f"ctrforce live: the {what} at {address[0]}:{address[1]} closed the connection; "
                            "reconnecting"
                        )
                        break
                    handle(msg)
            except (ConnectionError, OSError) as e:
                if not self._stop.is_set():
                    self.say(f"ctrforce live: {what} at {address[0]}:{address[1]}: {e}; reconnecting")
            finally:
                sock.close()
            closed()

    def _on_actuation(self, msg):
        if msg.message_type != "STRING" or msg.device_name != self.actuation_name:
            return
        try:
            q = igtl.parse_actuation(msg.string, self.robot.tube_count)
        except ValueError as e:
            self.say(f"warning: actuation message '{msg.device_name}' skipped: {e}")
            return
        self.actuations.add(msg.timestamp, q)

    def _on_message(self, msg):
        if msg.message_type == "STRING":
            if self.actuation_address is None and not self.actuation_stdin:
                self._on_actuation(msg)
            return
        if msg.message_type not in ("TRANSFORM", "POSITION") or msg.device_name not in self.names:
            return
        k = self.names.index(msg.device_name)
        if self._pending is not None and abs(msg.timestamp - self._pending.t) > 1e-9:
            self._finish_pending()
        if self._pending is None:
            self._pending = Frame(msg.timestamp, len(self.names))
        f = self._pending
        try:
            f.positions[k], f.quaternions[k] = igtl.reading(msg)
        except (ValueError, TypeError, IndexError) as e:
            self.say(f"warning: tracker message '{msg.device_name}' skipped: {e}")
            return
        f.seen[k] = True
        f.received = time.perf_counter()
        if f.seen.all():
            self._finish_pending()

    def _idle(self):
        # A frame whose other sensors never came (a dropped message) is not held forever.
        if self._pending is not None and time.perf_counter() - self._pending.received > 0.25:
            self._finish_pending()

    def _stdin_actuations(self):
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
                self.say(f"warning: stdin actuation line skipped: {e}")
        # Said once stdin ends (the controller or the file behind it is done): the estimates go
        # on with the actuations read, which go stale after --stale.
        self.say(f"ctrforce live: actuation stdin ended after {count} samples")

    # --- estimation ------------------------------------------------------------------------

    def _finish_pending(self):
        f, self._pending = self._pending, None
        if f is None:
            return
        self.frames += 1
        a = self.actuations.at(f.t)
        if a is None or f.t - a[0] > self.stale:
            self.not_estimated += 1
            why = "no actuation yet" if a is None else f"latest actuation {f.t - a[0]:.3f} s old (--stale {self.stale})"
            self._warn(
                "stale", f"warning: tracker frame at t = {f.t:.6f}: {why}: not estimated ({self.not_estimated} so far)"
            )
            return
        n = self.robot.tube_count
        q = self.frame.actuation_to_model(_core.Actuation(a[1][:n], a[1][n:]))
        positions = np.asarray(self.frame.positions_to_base(f.positions))
        try:
            q.validate(self.robot, f"actuation at t = {a[0]:.6f}")
            if self.orientations:
                e = self.estimator.update(f.t, q, positions, np.asarray(self.frame.orientations_to_base(f.quaternions)))
            else:
                e = self.estimator.update(f.t, q, positions)
        except (_core.InputError, _core.ConvergenceError) as err:
            self.not_estimated += 1
            self.say(f"warning: tracker frame at t = {f.t:.6f}: {err}: not estimated")
            return
        for w in self.plausibility.check(positions, np.asarray(e.sensors), float(q.beta[0])):
            self._warn(tuple(w.split()[:3]), f"warning: tracker frame at t = {f.t:.6f}: {w}")  # per sensor, kind
        self._emit(e)
        self.latencies.append(time.perf_counter() - f.received)
        self.estimates += 1

    def _emit(self, e):
        if self.out is not None:
            try:
                if self.estimates == 0:
                    self.out.write(_core.estimate_csv_header(len(self.forces), self.uncertainty, len(self.sensors)))
                self.out.write(_core.estimate_csv_row(e))
                self.out.flush()
            except OSError as err:  # a full disk, a closed pipe: the run stops, it is not a tracker problem
                name = getattr(self.out, "name", "the estimates output")
                raise LiveError(f"{name}: write failed ({err.strerror or err})") from None
        if self.server is None:
            return
        shape = self.estimator.shape()
        mm = 1e3
        pts = np.asarray(shape.positions) * mm
        tip = np.eye(4)
        tip[:3, :3] = np.asarray(shape.rotations[-1])
        tip[:3, 3] = np.asarray(e.tip) * mm
        msgs = [pyigtl.TransformMessage(tip, timestamp=e.t, device_name="CtrTip")]
        s = np.asarray(shape.s)
        forces = np.asarray(e.forces)
        std = np.asarray(e.force_std) if self.uncertainty else np.zeros_like(forces)
        for k, frac in enumerate(self.forces):
            at = np.array([np.interp(frac * s[-1], s, pts[:, c]) for c in range(3)])
            m = np.eye(4)
            m[:3, :3] = _frame_along(forces[k])
            m[:3, 3] = at
            fm = pyigtl.TransformMessage(m, timestamp=e.t, device_name=f"CtrForce{k + 1}")
            fm.header_version = 2
            fm.metadata = {
                "ForceN": " ".join(f"{v:.6g}" for v in forces[k]),
                "ForceStdN": " ".join(f"{v:.6g}" for v in std[k]),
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

    # --- the run ----------------------------------------------------------------------------

    def run(self):
        """Until stop() (or Ctrl-C in the CLI); returns the number of estimates."""
        self._threads = []
        if self.actuation_address is not None:
            self._threads.append(
                threading.Thread(
                    target=self._stream,
                    args=(self.actuation_address, "actuation server", self._on_actuation),
                    daemon=True,
                )
            )
        if self.actuation_stdin:
            self._threads.append(threading.Thread(target=self._stdin_actuations, daemon=True))
        for th in self._threads:
            th.start()
        reporter = threading.Thread(target=self._report_latency, daemon=True)
        reporter.start()
        try:
            self._stream(self.tracker_address, "tracker server", self._on_message, self._idle, self._finish_pending)
        finally:
            self._finish_pending()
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
                self.say(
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
    for name, value in (("--warn-distance", args.warn_distance), ("--warn-jump", args.warn_jump)):
        if not value >= 0:
            raise LiveError(f"{name} {value:g}: must be >= 0 (0: off)")
    tracker_address, settings = _settings(args)
    out = open(args.out, "w") if args.out not in (None, "-") else sys.stdout

    def say(line):
        print(line, file=sys.stderr, flush=True)

    plausibility = _core.PlausibilityCheck(args.warn_distance, args.warn_jump)
    live = Live(
        robot,
        tracker_address,
        settings,
        tracker=frame,
        options=options,
        pcs_options=pcs,
        plausibility=plausibility,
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
    forces = _core._parse_locations(args.forces or "tip", "--forces")
    try:
        tracker_address = igtl.parse_address(args.igtl, "--igtl")
        actuation_address = igtl.parse_address(args.actuation_igtl, "--actuation-igtl") if args.actuation_igtl else None
    except ValueError as e:
        raise LiveError(str(e)) from None
    settings = LiveSettings(
        sensors=sensors,
        forces=forces,
        sensor_names=[s.strip() for s in args.sensor_names.split(",")] if args.sensor_names else None,
        actuation_name=args.actuation_name,
        actuation_address=actuation_address,
        actuation_stdin=args.actuation_stdin,
        stale=args.stale,
        orientations=args.orientations,
        serve_port=args.serve_port,
        serve_host=args.serve_host,
        latency_every=args.latency_every,
    )
    return tracker_address, settings
