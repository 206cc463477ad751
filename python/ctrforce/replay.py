"""``ctrforce replay``: serve a tracker log as a PLUS-like OpenIGTLink server, so ``ctrforce
live`` (or 3D Slicer) can be tried without hardware.

Per log row, at the log's time stamp: the actuation as a STRING (``--actuation-name``), then
one TRANSFORM per sensor (``Sensor<k>ToTracker``): the position as written in the log (its
frame and units), the rotation from ``qw_k..qz_k`` where the log has them, identity otherwise.
A missing position is sent as PLUS sends a sensor out of the field: identity, metadata
``TransformStatus = INVALID``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from . import _core, igtl


class ReplayError(ValueError):
    """A log replay cannot start (the message names the file and line)."""


def read_log(path):
    """(t (N,), q (N, 2n), positions (N, NS, 3), quaternions (N, NS, 4) or None) of a tracker log,
    as written (the C++ reader: its errors as ReplayError)."""
    try:
        log = _core.TrackerLog.read(str(path))
    except _core.InputError as e:
        raise ReplayError(str(e)) from None
    if log.rows == 0:
        raise ReplayError(f"{path}: no samples")
    return log.t, log.q, log.positions, log.orientations


def replay(
    path,
    port,
    host="127.0.0.1",
    rate=40.0,
    sensor_names=None,
    actuation_name="Actuation",
    wait=True,
    loop=False,
    say=print,
):
    """Serve the log; returns the number of samples sent. rate: samples per second (0: as fast as
    the clients take them); wait: start when the first client connects."""
    t, q, pos, quat = read_log(path)
    ns = pos.shape[1]
    names = sensor_names or [f"Sensor{k}ToTracker" for k in range(1, ns + 1)]
    if len(names) != ns:
        raise ReplayError(f"--sensor-names: {len(names)} names for {ns} sensor(s) in {path}")
    server = igtl.Server(port, host)
    say(f"ctrforce replay: serving {path} ({len(t)} samples, {ns} sensor(s)) on {host}:{server.port}")
    sent = 0
    try:
        if wait:
            while not server.connected.wait(0.2):
                pass
        while True:
            start = time.monotonic()
            for i in range(len(t)):
                if rate > 0:
                    delay = start + i / rate - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                msgs = [] if actuation_name is None else [igtl.actuation_message(q[i], actuation_name, t[i])]
                for k in range(ns):
                    ok = bool(np.all(np.isfinite(pos[i, k])))
                    msgs.append(igtl.transform(pos[i, k], None if quat is None else quat[i, k], names[k], t[i], ok))
                server.send(*msgs)
                sent += 1
            if not loop:
                break
            t = t + (t[-1] - t[0]) + (t[1] - t[0] if len(t) > 1 else 1.0)  # a loop keeps time increasing
        time.sleep(0.2)  # let the last messages drain before closing
    finally:
        server.close()
    return sent


def main(args):
    """``ctrforce replay`` (arguments from ctrforce.cli)."""
    names = [s.strip() for s in args.sensor_names.split(",")] if args.sensor_names else None

    def say(line):
        print(line, file=sys.stderr, flush=True)

    sent = replay(
        args.log,
        args.igtl_port,
        args.host,
        args.rate,
        names,
        None if args.no_actuation else args.actuation_name,
        not args.no_wait,
        args.loop,
        say,
    )
    say(f"ctrforce replay: {sent} samples sent")
    return 0
