"""ctrforce replay | live | view over real sockets on localhost: every tracker sample gets one
estimate, equal to `ctrforce estimate` on the same log; a restarted tracker server is
reconnected; a malformed message is skipped; the view writes a recording that opens."""

import collections
import csv
import os
import select
import signal
import socket
import subprocess
import threading
import time

import numpy as np
import pyigtl  # noqa: F401 -- a declared dependency (requirements-dev): missing, the run fails
import pytest

import ctrforce
from ctrforce import igtl

SCENARIO = """name = "live test: a tip force on a moving robot"
samples = 60
dt = 0.025
sensors = [1.0]
noise_rms_3d = 0.0005
[path]
waypoints = [[0.785, 0, 0, 0.2, 0.12, 0.06], [1.047, 0.628, -1.047, 0.21, 0.14, 0.07]]
[[load]]
type = "tip"
force = [0.0, 0.03, 0.0]
"""


def start(cli, *args, **kw):
    return subprocess.Popen(
        [cli, *map(str, args)],
        stdout=kw.pop("stdout", subprocess.DEVNULL),
        stderr=subprocess.PIPE,
        stdin=kw.pop("stdin", subprocess.DEVNULL),
        text=True,
        **kw,
    )


def first_line_with(proc, text, timeout=30.0):
    """The first stderr line of proc containing text (the lines before it are returned too)."""
    seen = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        r, _, _ = select.select([proc.stderr], [], [], 0.2)
        if r:
            line = proc.stderr.readline()
            if not line:
                break
            seen.append(line)
            if text in line:
                return line, seen
    proc.kill()
    raise AssertionError(f"no '{text}' from {proc.args[1]} within {timeout} s: {''.join(seen)}")


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def wait_rows(path, n, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if os.path.exists(path) and len(rows(path)) >= n:
            return
        time.sleep(0.1)
    raise AssertionError(f"{path}: {len(rows(path)) if os.path.exists(path) else 0} rows of {n}")


def wait_for(condition, what, timeout=60.0):
    """Until condition() holds: an event; the timeout only guards against a hang."""
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, f"{what} never came"
        time.sleep(0.01)


def stop(proc, timeout=30):
    if proc.stdin is not None and proc.stdin.closed:  # closed by the test: communicate would flush it
        proc.stdin = None
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


class Collector(threading.Thread):
    """A plain OpenIGTLink client of `ctrforce live --serve-port` that keeps every message."""

    def __init__(self, port, host="127.0.0.1"):
        super().__init__(daemon=True)
        self.sock = socket.create_connection((host, port), timeout=5)
        self.sock.settimeout(0.2)
        self.messages = []
        self.done = False
        self.start()

    def run(self):
        while not self.done:
            try:
                m = igtl.read_message(self.sock)
            except socket.timeout:
                continue
            except OSError:
                return
            if m is None:
                return
            self.messages.append(m)


@pytest.fixture(scope="module")
def logs(tmp_path_factory, cli, table2_path):
    d = tmp_path_factory.mktemp("live")
    (d / "scenario.toml").write_text(SCENARIO)
    subprocess.run(
        [cli, "simulate", "--robot", table2_path, "--scenario", d / "scenario.toml", "--out", d / "log.csv"],
        check=True,
        capture_output=True,
    )
    lines = (d / "log.csv").read_text().splitlines()
    head = lines[0].split(",")
    drop = lines[30].split(",")  # sample 30: the sensor out of the field
    for c in ("x_1", "y_1", "z_1"):
        drop[head.index(c)] = ""
    lines[30] = ",".join(drop)
    (d / "log.csv").write_text("\n".join(lines) + "\n")
    (d / "a.csv").write_text("\n".join(lines[:31]) + "\n")
    (d / "b.csv").write_text("\n".join([lines[0]] + lines[31:]) + "\n")
    subprocess.run(
        [cli, "estimate", "--robot", table2_path, "--log", d / "log.csv", "--out", d / "ref.csv"],
        check=True,
        capture_output=True,
    )
    return d


def same_estimates(live_csv, ref_csv):
    a, b = rows(live_csv), rows(ref_csv)
    assert len(a) == len(b) == 60
    assert list(a[0]) == list(b[0])  # the columns of ctrforce estimate
    for ra, rb in zip(a, b):
        assert ra["status"] == rb["status"]
        assert abs(float(ra["t"]) - float(rb["t"])) < 1e-8
        for c in ("fx_1", "fy_1", "fz_1"):  # positions travel as float32: 1e-8 m
            assert abs(float(ra[c]) - float(rb[c])) < 1e-6, (c, ra["t"])
        for c in ("tip_x", "tip_y", "tip_z"):
            assert abs(float(ra[c]) - float(rb[c])) < 1e-7, (c, ra["t"])
    assert [r["status"] for r in a].count("predicted") == 1  # the dropout row, predicted through


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_replay_live_and_view_serve_one_estimate_per_sample(cli, logs, table2_path, tmp_path):
    port = free_port()  # the tracker's: live starts first and retries until replay listens there
    live = start(
        cli,
        "live",
        "--robot",
        table2_path,
        "--igtl",
        f"127.0.0.1:{port}",
        "--serve-port",
        0,
        "--out",
        tmp_path / "live.csv",
        "--latency-every",
        0.5,
    )
    line, _ = first_line_with(live, "serving estimates on")
    serve = int(line.split(" on ")[1].split()[0].split(":")[1])
    collector = Collector(serve)
    view = start(cli, "view", "--igtl", f"127.0.0.1:{serve}", "--samples", 60, "--save", tmp_path / "live.rrd")
    first_line_with(view, "following")
    replay = start(cli, "replay", "--log", logs / "log.csv", "--igtl-port", port, "--rate", 100)
    first_line_with(replay, "serving")
    # replay waits for its first client (live), which already serves the collector and the view
    assert replay.wait(timeout=60) == 0, replay.stderr.read()
    wait_rows(tmp_path / "live.csv", 60)
    wait_for(lambda: sum(m.device_name == "CtrBackbone" for m in collector.messages) >= 60, "the 60th backbone")
    rc, err = stop(live)
    assert rc == 130, err
    assert "60 tracker frames, 60 estimates, 0 not estimated" in err
    assert "latency median" in err
    same_estimates(tmp_path / "live.csv", logs / "ref.csv")
    collector.done = True
    names = collections.Counter(m.device_name for m in collector.messages)
    assert names["CtrTip"] == 60 and names["CtrForce1"] == 60 and names["CtrBackbone"] == 60, names
    ref = rows(logs / "ref.csv")
    forces = [m for m in collector.messages if m.device_name == "CtrForce1"]
    for m, r in zip(forces, ref):
        f = [float(v) for v in m.metadata["ForceN"].split()]
        assert np.allclose(f, [float(r[c]) for c in ("fx_1", "fy_1", "fz_1")], rtol=1e-4, atol=1e-7)
    tips = [m for m in collector.messages if m.device_name == "CtrTip"]
    assert np.allclose(
        np.asarray(tips[-1].matrix)[:3, 3], 1e3 * np.array([float(ref[-1][f"tip_{c}"]) for c in "xyz"]), atol=1e-3
    )  # mm
    backbone = [m for m in collector.messages if m.device_name == "CtrBackbone"][-1]
    assert np.linalg.norm(np.asarray(backbone.points)[-1] - np.asarray(tips[-1].matrix)[:3, 3]) < 1e-2
    _, verr = view.communicate(timeout=30)
    assert view.returncode == 0, verr
    recorded = recording_rows(tmp_path / "live.rrd")
    assert recorded["/plots/force_1/fy"] == 60 and recorded["/scene/backbone"] == 60, recorded


def recording_rows(path):
    import rerun as rr

    counts = collections.Counter()
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        counts[chunk.entity_path] += chunk.num_rows
    return counts


def test_live_reconnects_to_a_restarted_tracker_server(cli, logs, table2_path, tmp_path):
    replay = start(cli, "replay", "--log", logs / "a.csv", "--igtl-port", 0, "--rate", 100)
    line, _ = first_line_with(replay, "serving")
    port = int(line.split(" on ")[1].split(":")[1])
    live = start(cli, "live", "--robot", table2_path, "--igtl", f"127.0.0.1:{port}", "--out", tmp_path / "live.csv")
    wait_rows(tmp_path / "live.csv", 30)
    replay.kill()  # the tracker server dies (SIGKILL: no goodbye)
    replay.wait()
    first_line_with(live, "reconnecting")
    replay = start(cli, "replay", "--log", logs / "b.csv", "--igtl-port", port, "--rate", 100)
    first_line_with(replay, "serving")
    assert replay.wait(timeout=60) == 0
    wait_rows(tmp_path / "live.csv", 60)
    rc, err = stop(live)
    assert rc == 130 and "60 estimates" in err, err
    same_estimates(tmp_path / "live.csv", logs / "ref.csv")


def test_live_skips_a_malformed_message_and_stops_cleanly(cli, table2_path, tmp_path):
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    live = start(cli, "live", "--robot", table2_path, "--igtl", f"127.0.0.1:{port}", "--out", tmp_path / "live.csv")
    server.settimeout(30)
    conn, _ = server.accept()
    q = [0.785, 0.0, 0.0, 0.2, 0.12, 0.06]
    tip = [0.0595, 0.0140, 0.1832]

    def sample(t):
        return (
            igtl.actuation_message(q, "Actuation", t).pack() + igtl.transform(tip, None, "Sensor1ToTracker", t).pack()
        )

    bad_crc = bytearray(igtl.transform(tip, None, "Sensor1ToTracker", 0.02).pack())
    bad_crc[-5] ^= 0xFF  # a flipped body byte: CRC mismatch
    short = bytearray(igtl.transform(tip, None, "Sensor1ToTracker", 0.02).pack())
    body = bytes(short[58:70])  # a TRANSFORM body cut to 12 bytes, with a CRC that matches it
    header = bytearray(short[:58])
    header[42:50] = len(body).to_bytes(8, "big")
    header[50:58] = igtl.CRC64(body).to_bytes(8, "big")
    conn.sendall(sample(0.0) + bytes(bad_crc) + bytes(header) + body + sample(0.025))
    wait_rows(tmp_path / "live.csv", 2)  # the second frame came after the malformed ones
    conn.close()
    server.close()
    rc, err = stop(live)
    assert rc == 130, err
    assert err.count("malformed message skipped") == 2, err
    assert "CRC mismatch" in err
    assert len(rows(tmp_path / "live.csv")) == 2


def test_view_records_a_finished_run(cli, logs, table2_path, tmp_path):
    subprocess.run(
        [
            cli,
            "estimate",
            "--robot",
            table2_path,
            "--log",
            logs / "log.csv",
            "--out",
            tmp_path / "e.csv",
            "--shape-out",
            tmp_path / "s.csv",
        ],
        check=True,
        capture_output=True,
    )
    r = subprocess.run(
        [
            cli,
            "view",
            "--log",
            logs / "log.csv",
            "--estimates",
            tmp_path / "e.csv",
            "--shapes",
            tmp_path / "s.csv",
            "--save",
            tmp_path / "run.rrd",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    counts = recording_rows(tmp_path / "run.rrd")
    for entity in (
        "/scene/backbone",
        "/scene/forces",
        "/plots/force_1/fx",
        "/plots/force_1/fx_plus_sigma",
        "/plots/tip_error_mm",
    ):
        assert counts[entity] == 60, (entity, counts)
    assert counts["/scene/measured"] == 60


def test_live_and_replay_errors_are_one_line(cli, table2_path, tmp_path):
    r = subprocess.run(
        [cli, "live", "--robot", table2_path, "--igtl", "localhost:99999"], capture_output=True, text=True, timeout=30
    )
    assert r.returncode == 1 and r.stderr.strip() == "error: --igtl 'localhost:99999': port must be in 1..65535"
    for option, value, message in (
        ("--forces", "3.0", "error: --forces: fraction 3 must be in (0, 1]"),  # not 3 points: a fraction
        ("--sensors", "0.5,x", "error: --sensors: 'x' is not a number (in '0.5,x')"),
        ("--warn-jump", "-1", "error: --warn-jump -1: must be >= 0 (0: off)"),
    ):
        args = [cli, "live", "--robot", table2_path, "--igtl", "127.0.0.1:1", option, value]
        r = subprocess.run(args, capture_output=True, text=True, timeout=30)
        assert r.returncode == 1 and r.stderr.strip() == message, (option, r.stderr)
    (tmp_path / "bad.csv").write_text("t,x_1\n0,1\n")
    r = subprocess.run(
        [cli, "replay", "--log", tmp_path / "bad.csv", "--igtl-port", "0"], capture_output=True, text=True, timeout=30
    )
    assert (
        r.returncode == 1
        and "bad.csv:1: need columns t, alpha_k and beta_k per tube, x_k, y_k and z_k per sensor" in r.stderr
    )


def actuation_lines(log):
    """t,alpha..,beta.. of every row of a log (what a robot controller would stream)."""
    out = []
    for r in rows(log):
        keys = ["t"] + [k for k in r if k.startswith("alpha_")] + [k for k in r if k.startswith("beta_")]
        out.append(",".join(r[k] for k in keys))
    return out


def test_live_takes_the_actuation_from_stdin_or_a_second_server(cli, logs, table2_path, tmp_path):
    # stdin: the controller's CSV lines, then the tracker (without actuation messages)
    port = free_port()
    live = start(
        cli,
        "live",
        "--robot",
        table2_path,
        "--igtl",
        f"127.0.0.1:{port}",
        "--actuation-stdin",
        "--out",
        tmp_path / "stdin.csv",
        stdin=subprocess.PIPE,
    )
    live.stdin.write("t,alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3\n" + "\n".join(actuation_lines(logs / "log.csv")))
    live.stdin.write("\n")
    live.stdin.close()  # the lines are read before the first frame arrives: live says so at EOF
    first_line_with(live, "actuation stdin ended after 60 samples")
    replay = start(cli, "replay", "--log", logs / "log.csv", "--igtl-port", port, "--rate", 100, "--no-actuation")
    assert replay.wait(timeout=60) == 0
    wait_rows(tmp_path / "stdin.csv", 60)
    rc, err = stop(live)
    assert rc == 130 and "60 estimates, 0 not estimated" in err, err
    same_estimates(tmp_path / "stdin.csv", logs / "ref.csv")

    # a second OpenIGTLink server (the robot controller) with the actuation STRINGs
    controller = socket.create_server(("127.0.0.1", 0))
    controller.settimeout(30)
    port, cport = free_port(), controller.getsockname()[1]
    live = start(
        cli,
        "live",
        "--robot",
        table2_path,
        "--igtl",
        f"127.0.0.1:{port}",
        "--actuation-igtl",
        f"127.0.0.1:{cport}",
        "--out",
        tmp_path / "second.csv",
    )
    conn, _ = controller.accept()
    for line in actuation_lines(logs / "log.csv"):
        v = [float(x) for x in line.split(",")]
        conn.sendall(igtl.actuation_message(v[1:], "Actuation", v[0]).pack())
    # one stream, read in order: the warning about a last, short actuation says the 60 before it are in
    conn.sendall(igtl.actuation_message([0.0], "Actuation", 2.0).pack())
    first_line_with(live, "actuation message 'Actuation' skipped: expected 6 numbers")
    replay = start(cli, "replay", "--log", logs / "log.csv", "--igtl-port", port, "--rate", 100, "--no-actuation")
    assert replay.wait(timeout=60) == 0
    wait_rows(tmp_path / "second.csv", 60)
    rc, err = stop(live)
    conn.close()
    controller.close()
    assert rc == 130 and "60 estimates, 0 not estimated" in err, err
    same_estimates(tmp_path / "second.csv", logs / "ref.csv")


def test_live_does_not_use_a_stale_actuation(cli, logs, table2_path, tmp_path):
    port = free_port()
    live = start(
        cli,
        "live",
        "--robot",
        table2_path,
        "--igtl",
        f"127.0.0.1:{port}",
        "--actuation-stdin",
        "--stale",
        "0.1",
        "--out",
        tmp_path / "stale.csv",
        stdin=subprocess.PIPE,
    )
    first = actuation_lines(logs / "log.csv")[0]
    live.stdin.write(first + "\n")  # one actuation at t = 0, then nothing: stale after 0.1 s
    live.stdin.close()
    first_line_with(live, "actuation stdin ended after 1 samples")
    replay = start(cli, "replay", "--log", logs / "log.csv", "--igtl-port", port, "--rate", 100, "--no-actuation")
    assert replay.wait(timeout=60) == 0
    # the tracker stream is read in order: its end comes after the last frame was handled
    _, seen = first_line_with(live, "closed the connection")
    rc, err = stop(live)
    err = "".join(seen) + err
    assert rc == 130, err
    assert "60 tracker frames, 5 estimates, 55 not estimated" in err, err  # t = 0, .., 0.1 s at dt = 0.025
    assert "(--stale 0.1): not estimated" in err


def test_live_stops_with_an_error_when_its_output_cannot_be_written(cli, logs, table2_path):
    port = free_port()
    live = start(cli, "live", "--robot", table2_path, "--igtl", f"127.0.0.1:{port}", "--out", "/dev/full")
    replay = start(cli, "replay", "--log", logs / "log.csv", "--igtl-port", port, "--rate", 100)
    _, err = live.communicate(timeout=60)  # it ends by itself: a failed write is the end of the run
    replay.kill()
    assert live.returncode == 1, err
    assert "error: /dev/full: write failed" in err


def quaternion_product(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


@pytest.fixture(scope="module")
def coils(tmp_path_factory, cli, table2_path):
    """Two 6-DOF coils (0.5 and 1 of beta_1) on a loaded moving robot: the log in the base frame
    (base.csv), and the same log as a tracker turned 90 deg about z, shifted and in mm, with
    encoder zeros, records it (tracker.csv, tracker.toml)."""
    d = tmp_path_factory.mktemp("coils")
    scenario = SCENARIO.replace("samples = 60", "samples = 40").replace("sensors = [1.0]", "sensors = [0.5, 1.0]")
    (d / "scenario.toml").write_text(
        scenario.replace("noise_rms_3d = 0.0005\n", "noise_rms_3d = 0.0005\norientations = true\n")
    )
    subprocess.run(
        [cli, "simulate", "--robot", table2_path, "--scenario", d / "scenario.toml", "--out", d / "base.csv"],
        check=True,
        capture_output=True,
    )
    h = np.sqrt(0.5)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # base from tracker
    frame = ctrforce.TrackerFrame(turn, [12.0, -7.0, 30.0], "mm", None, [0.1, 0.0, 0.0], [0.002, 0.0, 0.0])
    (d / "tracker.toml").write_text(ctrforce.format_tracker_toml(frame, "the test's tracker"))
    out = []
    for r in rows(d / "base.csv"):
        q = ctrforce.Actuation([float(r[f"alpha_{i}"]) for i in (1, 2, 3)], [float(r[f"beta_{i}"]) for i in (1, 2, 3)])
        log_q = frame.actuation_to_log(q)
        for i in range(3):
            r[f"alpha_{i + 1}"], r[f"beta_{i + 1}"] = repr(float(log_q.alpha[i])), repr(float(log_q.beta[i]))
        for k in (1, 2):
            p = np.asarray(frame.positions_to_log(np.array([[float(r[f"{c}_{k}"]) for c in "xyz"]])))[0]
            qb = np.array([float(r[f"q{c}_{k}"]) for c in "wxyz"])
            ql = quaternion_product([h, 0.0, 0.0, -h], qb)  # R^-1 q_base: the coil in the tracker's axes
            for c, v in zip("xyz", p):
                r[f"{c}_{k}"] = repr(float(v))
            for c, v in zip("wxyz", ql):
                r[f"q{c}_{k}"] = repr(float(v))
        out.append(r)
    with open(d / "tracker.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(out[0]))
        w.writeheader()
        w.writerows(out)
    (d / "estimator.toml").write_text('method = "kpcs"\nposition_noise = 0.0005\n')
    (d / "no_orientations.toml").write_text("position_noise = 0.0005\norientation_noise = 0\n")
    common = ["--robot", table2_path, "--log", d / "base.csv", "--sensors", "0.5,1", "--forces", "0.5,1"]
    for name, config in (("ref", "estimator.toml"), ("ref_positions_only", "no_orientations.toml")):
        own = ["--config", d / config, "--method", "iekf", "--out", d / f"{name}.csv"]
        subprocess.run([cli, "estimate", *common, *own], check=True, capture_output=True)
    return d


def assert_same_rows(a_csv, b_csv, n, forces):
    """Same columns, statuses, times, forces and tips (positions travel as float32)."""
    a, b = rows(a_csv), rows(b_csv)
    assert len(a) == len(b) == n
    assert list(a[0]) == list(b[0])
    for ra, rb in zip(a, b):
        assert ra["status"] == rb["status"] and abs(float(ra["t"]) - float(rb["t"])) < 1e-8
        for c in [f"f{x}_{k}" for k in range(1, forces + 1) for x in "xyz"]:
            assert abs(float(ra[c]) - float(rb[c])) < 2e-6, (c, ra["t"], ra[c], rb[c])
        for c in ("tip_x", "tip_y", "tip_z"):
            assert abs(float(ra[c]) - float(rb[c])) < 1e-7, (c, ra["t"])


def test_live_and_replay_options_reach_the_estimator(cli, coils, table2_path, tmp_path):
    """Two coils under their own message names, in a turned, shifted mm tracker frame with encoder
    zeros, their orientations used, two forces, an estimator file overridden by --method, served
    on another loopback address: live equals `ctrforce estimate` on the base-frame log."""
    host, port = "127.0.0.2", free_port()
    where = ["--igtl", f"{host}:{port}", "--serve-host", host, "--serve-port", 0, "--out", tmp_path / "live.csv"]
    sensors = ["--tracker", coils / "tracker.toml", "--orientations", "--sensors", "0.5,1"]
    sensors += ["--sensor-names", "CoilA,CoilB", "--actuation-name", "Encoders"]
    estimator = ["--forces", "0.5,1", "--config", coils / "estimator.toml", "--method", "iekf"]
    live = start(cli, "live", "--robot", table2_path, *where, *sensors, *estimator)
    line, _ = first_line_with(live, "serving estimates on")
    assert f"on {host}:" in line
    collector = Collector(int(line.split(" on ")[1].split()[0].split(":")[1]), host)
    names = ["--sensor-names", "CoilA,CoilB", "--actuation-name", "Encoders"]
    replay = start(
        cli, "replay", "--log", coils / "tracker.csv", "--igtl-port", port, "--host", host, "--rate", 100, *names
    )
    assert replay.wait(timeout=60) == 0, replay.stderr.read()
    wait_rows(tmp_path / "live.csv", 40)
    wait_for(lambda: sum(m.device_name == "CtrForce2" for m in collector.messages) >= 40, "the 40th CtrForce2")
    rc, err = stop(live)
    collector.done = True
    assert rc == 130 and "40 tracker frames, 40 estimates, 0 not estimated" in err, err
    assert_same_rows(tmp_path / "live.csv", coils / "ref.csv", 40, 2)
    # the coils' axes carry information: without them the estimate is another one
    ref, plain = rows(coils / "ref.csv"), rows(coils / "ref_positions_only.csv")
    assert max(abs(float(a["fy_1"]) - float(b["fy_1"])) for a, b in zip(ref, plain)) > 1e-4
    middle = [m for m in collector.messages if m.device_name == "CtrForce1"]
    assert np.allclose(
        [float(v) for v in middle[-1].metadata["ForceN"].split()], [float(ref[-1][f"f{c}_1"]) for c in "xyz"], atol=1e-6
    )


def test_replay_starts_without_a_client_and_loops_with_time_increasing(cli, logs):
    # --no-wait: nobody connects, every sample is sent (a replay that waited would hang here)
    r = subprocess.run(
        [cli, "replay", "--log", logs / "a.csv", "--igtl-port", "0", "--no-wait", "--rate", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0 and "30 samples sent" in r.stderr, r.stderr  # a.csv: t = 0 .. 0.725 s
    # --loop: the second pass continues the clock one step after the last row
    replay = start(cli, "replay", "--log", logs / "a.csv", "--igtl-port", 0, "--rate", 200, "--loop")
    line, _ = first_line_with(replay, "serving")
    collector = Collector(int(line.split(" on ")[1].split(":")[1]))

    def frames():
        return [m.timestamp for m in collector.messages if m.device_name == "Sensor1ToTracker"]

    wait_for(lambda: len(frames()) >= 70, "two passes of the log")
    replay.kill()
    replay.wait()
    collector.done = True
    t = np.array(frames())
    assert t[0] == pytest.approx(0.0, abs=1e-6)  # waited for this client: the first row first
    np.testing.assert_allclose(np.diff(t[:70]), 0.025, atol=1e-6)  # 0.725 s, then 0.75 s: no step back
    assert t[30] == pytest.approx(0.75, abs=1e-6)


def test_view_draws_a_tracker_frame_log_with_two_forces_at_their_points(cli, coils, table2_path, tmp_path):
    est = ["--robot", table2_path, "--log", coils / "tracker.csv", "--tracker", coils / "tracker.toml"]
    est += ["--sensors", "0.5,1", "--forces", "0.5,1", "--out", tmp_path / "e.csv", "--shape-out", tmp_path / "s.csv"]
    subprocess.run([cli, "estimate", *est], check=True, capture_output=True)
    r = subprocess.run(
        [cli, "view", "--log", coils / "tracker.csv", "--estimates", tmp_path / "e.csv", "--shapes", tmp_path / "s.csv"]
        + ["--tracker", coils / "tracker.toml", "--forces", "0.5,1", "--force-scale", "0.25"]
        + ["--save", tmp_path / "v.rrd"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    import rerun as rr

    batches = {}
    for chunk in rr.chunk.RrdReader(str(tmp_path / "v.rrd")).stream():
        batches.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())

    def column(entity, name):
        return [v for b in batches[entity] for v in b.column(name).to_pylist()]

    base, est_rows = rows(coils / "base.csv"), rows(tmp_path / "e.csv")
    measured = np.array(column("/scene/measured", "Points3D:positions"))  # (40, 2, 3), base frame, m
    truth = np.array([[[float(b[f"{c}_{k}"]) for c in "xyz"] for k in (1, 2)] for b in base])
    np.testing.assert_allclose(measured, truth, atol=1e-6)  # the tracker file undone (float32 in the recording)
    origins = np.array(column("/scene/forces", "Arrows3D:origins"))
    vectors = np.array(column("/scene/forces", "Arrows3D:vectors"))
    F = np.array([[[float(e[f"f{c}_{k}"]) for c in "xyz"] for k in (1, 2)] for e in est_rows])
    np.testing.assert_allclose(vectors, 0.25 * F, atol=1e-7)
    tips = np.array([[float(e[f"tip_{c}"]) for c in "xyz"] for e in est_rows])
    np.testing.assert_allclose(origins[:, 1], tips, atol=1e-6)
    shape = [r for r in rows(tmp_path / "s.csv") if r["t"] == est_rows[-1]["t"]]
    s = np.array([float(r["s"]) for r in shape])
    half = [np.interp(0.5 * s[-1], s, [float(r[c]) for r in shape]) for c in "xyz"]
    np.testing.assert_allclose(origins[-1, 0], half, atol=1e-6)  # force 1 at half the arc length


def test_view_errors_are_one_line(cli, logs, coils, table2_path, tmp_path):
    port = free_port()  # nothing listens there
    cases = [
        ([], "error: view needs --log and --estimates (a finished run), or --igtl host:port (ctrforce live)"),
        (["--log", logs / "log.csv", "--estimates", coils / "ref.csv"], "has 60 rows"),
        (["--log", coils / "base.csv", "--estimates", coils / "ref.csv", "--forces", "1"], "has 2 forces, --forces"),
        (["--log", coils / "base.csv", "--estimates", coils / "ref.csv", "--forces", "0.5,x"], "--forces: 'x' is not"),
        (
            ["--log", tmp_path / "none.csv", "--estimates", coils / "ref.csv"],
            "none.csv: cannot open file (No such file or directory)",
        ),
        (["--igtl", f"127.0.0.1:{port}"], f"--igtl 127.0.0.1:{port}: cannot connect"),
        (["--igtl", "localhost"], "--igtl 'localhost': expected host:port"),
    ]
    for args, message in cases:
        r = subprocess.run([cli, "view", *map(str, args), "--save", tmp_path / "x.rrd"], capture_output=True, text=True)
        assert r.returncode == 1 and message in r.stderr, (args, r.stderr)
        assert r.stderr.startswith("error: ") and r.stderr.count("\n") == 1, r.stderr


def test_live_warns_about_implausible_measurements_as_estimate_does(cli, logs, table2_path, tmp_path):
    """A sensor 2 m off at one frame (a coil out of its field, a swapped sensor): live prints
    `ctrforce estimate`'s warnings for it; --warn-distance 0 --warn-jump 0 turn them off."""
    lines = (logs / "a.csv").read_text().splitlines()
    head = lines[0].split(",")
    row = lines[11].split(",")
    row[head.index("x_1")] = repr(float(row[head.index("x_1")]) + 2.0)
    lines[11] = ",".join(row)
    log = tmp_path / "jump.csv"
    log.write_text("\n".join(lines) + "\n")
    ref = subprocess.run(
        [cli, "estimate", "--robot", table2_path, "--log", log, "--out", tmp_path / "ref.csv"],
        capture_output=True,
        text=True,
    )
    assert ref.returncode == 0, ref.stderr
    expected = {line.split(": ", 3)[3] for line in ref.stderr.splitlines() if line.startswith("warning:")}
    assert any("from the estimated robot" in w for w in expected) and any("since the previous" in w for w in expected)
    for off in (False, True):
        port = free_port()
        quiet = ["--warn-distance", "0", "--warn-jump", "0"] if off else []
        out = tmp_path / f"live_{off}.csv"
        live = start(cli, "live", "--robot", table2_path, "--igtl", f"127.0.0.1:{port}", "--out", out, *quiet)
        replay = start(cli, "replay", "--log", log, "--igtl-port", port, "--rate", 100)
        assert replay.wait(timeout=60) == 0
        _, seen = first_line_with(live, "closed the connection")
        rc, err = stop(live)
        assert rc == 130, err
        warned = {line.split(": ", 2)[2].strip() for line in seen if "warning: tracker frame" in line}
        assert warned == (set() if off else expected), "".join(seen)


def unread_bytes(remote_port):
    """Bytes waiting in the receive queue of this machine's socket connected to remote_port
    (Linux /proc/net/tcp); None when there is no such socket."""
    with open("/proc/net/tcp") as f:
        for line in f.read().splitlines()[1:]:
            fields = line.split()
            local, remote, queues = fields[1], fields[2], fields[4]
            if int(remote.split(":")[1], 16) == remote_port and int(local.split(":")[1], 16) != remote_port:
                return int(queues.split(":")[1], 16)
    return None


def test_ctrl_c_stops_live_while_its_tracker_stalls_in_the_middle_of_a_message(cli, table2_path, tmp_path):
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    live = start(cli, "live", "--robot", table2_path, "--igtl", f"127.0.0.1:{port}", "--out", tmp_path / "live.csv")
    try:
        server.settimeout(30)
        conn, _ = server.accept()
        q, tip = [0.785, 0.0, 0.0, 0.2, 0.12, 0.06], [0.0595, 0.0140, 0.1832]
        whole = (
            igtl.actuation_message(q, "Actuation", 0.0).pack()
            + igtl.transform(tip, None, "Sensor1ToTracker", 0.0).pack()
        )
        half = igtl.transform(tip, None, "Sensor1ToTracker", 0.025).pack()[:40]  # a header cut short
        conn.sendall(whole + half)
        wait_rows(tmp_path / "live.csv", 1)
        wait_for(lambda: unread_bytes(port) == 0, "live reading the half message")  # now inside it
        rc, err = stop(live, timeout=30)
        assert rc == 130, err
        assert "1 tracker frames, 1 estimates" in err
    finally:
        live.kill()
        server.close()


def _live_and_estimate(cli, coils, table2_path, tmp_path, forces):
    """`ctrforce live --forces <forces>` on the coils' replayed tracker frames and `ctrforce
    estimate` with the same options on the base-frame log: (live rows, estimate rows, the
    CtrForce1 messages served), after checking that the 40 rows agree."""
    host, port = "127.0.0.1", free_port()
    where = ["--igtl", f"{host}:{port}", "--serve-port", 0, "--out", tmp_path / "live.csv"]
    names = ["--sensor-names", "CoilA,CoilB", "--actuation-name", "Encoders"]
    estimator = ["--sensors", "0.5,1", "--forces", forces, "--config", coils / "no_orientations.toml"]
    live = start(cli, "live", "--robot", table2_path, *where, "--tracker", coils / "tracker.toml", *names, *estimator)
    line, _ = first_line_with(live, "serving estimates on")
    collector = Collector(int(line.split(" on ")[1].split()[0].split(":")[1]), host)
    replay = [cli, "replay", "--log", coils / "tracker.csv", "--igtl-port", port, "--host", host, "--rate", 100]
    assert start(*replay, *names).wait(timeout=60) == 0
    wait_rows(tmp_path / "live.csv", 40)
    wait_for(lambda: sum(m.device_name == "CtrForce1" for m in collector.messages) >= 40, "the 40th CtrForce1")
    rc, err = stop(live)
    collector.done = True
    assert rc == 130, err
    ref = tmp_path / "ref.csv"
    est = [cli, "estimate", "--robot", table2_path, "--log", coils / "base.csv", *estimator, "--out", ref]
    subprocess.run(est, check=True, capture_output=True)
    a, b = rows(tmp_path / "live.csv"), rows(ref)
    assert_same_rows(tmp_path / "live.csv", ref, 40, 1 if "fx_1" in a[0] else 0)
    assert all(m.device_name != "CtrForce2" for m in collector.messages)
    return a, b, [m for m in collector.messages if m.device_name == "CtrForce1"]


def test_live_locates_a_contact_as_estimate_does(cli, coils, table2_path, tmp_path):
    """`--forces free` in live: the rows, s_1 and ss_1 of `ctrforce estimate --forces free`."""
    a, b, _ = _live_and_estimate(cli, coils, table2_path, tmp_path, "free")
    assert "s_1" in a[0] and "ss_1" in a[0]
    assert max(abs(float(x["s_1"]) - float(y["s_1"])) for x, y in zip(a, b)) < 1e-6


def test_live_estimates_a_line_load_as_estimate_does(cli, coils, table2_path, tmp_path):
    """`--forces line:3` in live: the rows of `ctrforce estimate --forces line:3` (Fx.., s_c,
    ss_c), and CtrForce1 the resultant at the centroid."""
    a, b, forces = _live_and_estimate(cli, coils, table2_path, tmp_path, "line:3")
    assert "s_c" in a[0] and "Fx" in a[0] and "fx_1" not in a[0]
    # Positions travel as float32; the resultant of a line basis amplifies their rounding more
    # than point forces do (3e-6 N seen on a 60 mN load): 1e-5 N is 0.02 % of it.
    for c, tol in (("Fx", 1e-5), ("Fy", 1e-5), ("Fz", 1e-5), ("s_c", 1e-4)):
        assert max(abs(float(x[c]) - float(y[c])) for x, y in zip(a, b)) < tol, c
    served = [float(v) for v in forces[39].metadata["ForceN"].split()]
    assert np.allclose(served, [float(a[39][c]) for c in ("Fx", "Fy", "Fz")], rtol=1e-5, atol=1e-9)
