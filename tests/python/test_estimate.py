import subprocess

import numpy as np
import pytest

import ctrforce
import ctrforce.testing

TIP_FORCE = np.array([0.0, 0.03, 0.0])


@pytest.fixture(scope="module")
def tip_log(table2_path):
    """(t, q, tip) of a Cosserat simulation of the paper path with a constant tip force."""
    n = 300
    truth = ctrforce.testing.truth_along(
        ctrforce.load_robot(table2_path),
        ctrforce.testing.paper_path,
        n,
        0.01,
        lambda q, t: ctrforce.Loads.tip(TIP_FORCE, q.beta[0]),
        [1.0],
    )
    t = np.array([s.t for s in truth])
    q = np.array([s.q.q for s in truth])
    tips = [s.truth.tip_position for s in truth]
    return t, q, np.array(tips)


def write_log(path, t, q, tips):
    with open(path, "w") as f:
        f.write("t,alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3,x_1,y_1,z_1,note\n")
        for k in range(len(t)):
            f.write(",".join(f"{v:.15g}" for v in [t[k], *q[k], *tips[k]]) + ",sim\n")


def read_csv(text):
    """Header and numeric columns; the status column (words) separately when present."""
    lines = text.strip().splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    numeric = [j for j, h in enumerate(header) if h != "status"]
    data = np.array([[float(r[j]) for j in numeric] for r in rows])
    if "status" in header:
        read_csv.status = [r[header.index("status")] for r in rows]
    return [header[j] for j in numeric], data


def run(cli, *args, stdin=None):
    return subprocess.run([cli, *args], capture_output=True, text=True, input=stdin, timeout=300)


def estimate(cli, robot, log, *args):
    """`ctrforce estimate --robot ROBOT --log LOG ARGS...`"""
    return run(cli, "estimate", "--robot", robot, "--log", str(log), *(str(a) for a in args))


def test_estimate_cli_round_trip(cli, table2_path, tip_log, tmp_path):
    t, q, tips = tip_log
    log = tmp_path / "log.csv"
    write_log(log, t, q, tips)
    out, shapes = tmp_path / "est.csv", tmp_path / "shapes.csv"
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--out", str(out), "--shape-out", str(shapes))
    assert p.returncode == 0, p.stderr
    header, data = read_csv(out.read_text())
    assert header == [
        "t", "fx_1", "fy_1", "fz_1", "sfx_1", "sfy_1", "sfz_1", "tip_x", "tip_y", "tip_z", "residual",
        "nis", "weakest_sv", "weakest_force", "weakest_dx", "weakest_dy", "weakest_dz", "noise_1", "omega_F",
    ]  # fmt: skip
    assert data.shape == (len(t), len(header))  # one row per input row, same order
    assert read_csv.status == ["ok"] * len(t)
    assert np.allclose(data[:, 0], t)
    f = data[150:, 1:4]
    assert np.all(np.abs(np.linalg.norm(f, axis=1) - 0.03) / 0.03 < 0.05)
    assert np.all(data[:, 4:7] > 0)  # error bars
    # a noise-free log: the learned tracker noise falls from its 1 mm start (at the pace of the
    # 200-sample forgetting window)
    noise = data[:, header.index("noise_1")]
    assert noise[0] == 1e-3 and noise[-1] < 0.3e-3 and np.all(data[:, header.index("omega_F")] > 0)
    tip = header.index("tip_x")
    assert np.all(np.linalg.norm(data[150:, tip : tip + 3] - tips[150:], axis=1) < 0.005 * q[150:, 3])
    sh_header, sh = read_csv(shapes.read_text())
    assert sh_header == ["t", "s", "x", "y", "z"]
    assert len(np.unique(sh[:, 0])) == len(t)
    last = sh[sh[:, 0] == t[-1]]
    assert np.all(np.diff(last[:, 1]) <= 1e-3 + 1e-12)
    assert np.allclose(last[-1, 2:], data[-1, tip : tip + 3], atol=1e-9)


def test_estimate_from_stdin_streams(cli, table2_path, tip_log, tmp_path):
    t, q, tips = tip_log
    log = tmp_path / "log.csv"
    write_log(log, t[:60], q[:60], tips[:60])
    p = run(
        cli,
        "estimate",
        "--robot",
        table2_path,
        "--log",
        "-",
        "--forces",
        "tip",
        "--sensors",
        "1.0",
        stdin=log.read_text(),
    )
    assert p.returncode == 0, p.stderr
    _, data = read_csv(p.stdout)
    assert data.shape == (60, 19)


def test_estimate_errors(cli, table2_path, tip_log, tmp_path):
    t, q, tips = tip_log
    log = tmp_path / "log.csv"
    write_log(log, t[:5], q[:5], tips[:5])
    lines = log.read_text().splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines[:3] + [lines[3].replace(lines[3].split(",")[8], "inf", 1)] + lines[4:]) + "\n")
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(bad), "--out", str(tmp_path / "e.csv"))
    assert p.returncode != 0
    assert p.stderr.strip() == f"error: {bad}:4: column 'y_1' is not finite"
    assert len((tmp_path / "e.csv").read_text().strip().splitlines()) == 1 + 2  # rows before the error are kept
    cfg = tmp_path / "obs.toml"
    cfg.write_text("theta = 10\nlambda = 3\n")
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--config", str(cfg))
    assert p.returncode != 0 and "obs.toml:2: unknown key 'lambda'" in p.stderr
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--sensors", "0.5,1")
    assert p.returncode != 0 and "missing column 'x_2'" in p.stderr
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(tmp_path / "none.csv"))
    assert p.returncode != 0 and "cannot open file" in p.stderr


def test_python_estimator_stream_and_batch(table2_path, tip_log):
    t, q, tips = tip_log
    robot = ctrforce.load_robot(table2_path)
    kpcs = ctrforce.ObserverOptions()
    kpcs.method = ctrforce.EstimatorMethod.Kpcs  # the mode figures below are the observer's
    est = ctrforce.Estimator(robot, [1.0], [1.0], kpcs)
    streamed = [est.update(t[k], ctrforce.Actuation.from_q(q[k]), tips[k][None, :]) for k in range(len(t))]
    assert streamed[-1].forces.shape == (1, 3)
    assert np.linalg.norm(streamed[-1].forces[0] - TIP_FORCE) < 0.05 * 0.03
    assert est.mode.max_real_eig_design <= -est.mode.theta * (1 - 1e-6)
    assert est.mode.max_real_eig_closed_loop < 0  # slower than theta: the damped directions
    shape = est.shape()
    assert shape.positions.shape[1] == 3
    batch = ctrforce.Estimator(robot, [1.0], [1.0], kpcs).run(ctrforce.TrackerLog(t, q, tips[:, None, :]))
    assert batch.forces.shape == (len(t), 1, 3)
    assert np.array_equal(batch.forces[:, 0], np.array([e.forces[0] for e in streamed]))  # the same loop
    two = ctrforce.TrackerLog(t, q, np.repeat(tips[:, None, :], 2, axis=1), source="two.csv")
    with pytest.raises(ctrforce.InputError, match="two.csv: sample 1: expected 1 sensor positions, got 2"):
        ctrforce.Estimator(robot, [1.0], [1.0]).run(two)


def test_sigterm_in_file_mode_keeps_every_processed_row(cli, table2_path, tip_log, tmp_path):
    # A long log (the path back and forth, 200 times); SIGTERM half a second in: the estimator
    # stops between samples, and every row it processed is on disk, complete, before it exits.
    import signal
    import time

    t, q, tips = tip_log
    reps = 200
    qq = np.concatenate([q if k % 2 == 0 else q[::-1] for k in range(reps)])
    pp = np.concatenate([tips if k % 2 == 0 else tips[::-1] for k in range(reps)])
    tt = np.arange(len(qq)) * 0.01
    log, out = tmp_path / "long.csv", tmp_path / "est.csv"
    write_log(log, tt, qq, pp)
    proc = subprocess.Popen(
        [cli, "estimate", "--robot", table2_path, "--log", str(log), "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
    )
    # Signalled once estimates are reaching the file (an event, not a time: the log lasts
    # thousands of samples); the bound only guards against a hang.
    deadline = time.monotonic() + 120
    while not (out.exists() and out.read_text().count("\n") >= 2):
        assert proc.poll() is None, "estimate ended before it was signalled"
        assert time.monotonic() < deadline, "no estimate reached the file"
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    lines = out.read_text().splitlines()
    assert lines[0].startswith("t,fx_1")
    rows = lines[1:]
    assert 0 < len(rows) < len(tt)
    assert all(len(r.split(",")) == len(lines[0].split(",")) for r in rows)
    assert f"after {len(rows)} samples" in err, err


def test_estimate_methods_and_dropouts(cli, table2_path, tip_log, tmp_path):
    """--method kpcs writes the paper observer's columns; a dropout row (nan positions) is
    predicted through and flagged, never an error or a missing row."""
    t, q, tips = tip_log
    log = tmp_path / "log.csv"
    holes = tips[:40].copy()
    holes[20] = np.nan
    write_log(log, t[:40], q[:40], holes)
    for method, columns in (("kpcs", 8), ("iekf", 19)):
        out = tmp_path / f"{method}.csv"
        p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--method", method, "--out", str(out))
        assert p.returncode == 0, p.stderr
        header, data = read_csv(out.read_text())
        assert data.shape == (40, columns)
        assert np.all(np.isfinite(data))
        assert read_csv.status[20] == "predicted" and read_csv.status.count("ok") == 39
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--method", "ekf")
    assert p.returncode != 0
    assert p.stderr.strip() == "error: --method: 'ekf' is not one of iekf, kpcs"


def test_live_mode_stops_when_its_output_is_gone(cli, table2_path, tip_log):
    # A tracker that keeps streaming; the reader of the estimates goes away after two rows. The
    # estimator must stop at its next write (SIGPIPE or a write error), not keep consuming.

    t, q, tips = tip_log
    proc = subprocess.Popen(
        [cli, "estimate", "--robot", table2_path, "--log", "-"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    rows = [",".join(f"{v:.15g}" for v in [t[k], *q[k], *tips[k]]) + ",sim\n" for k in range(len(t))]
    proc.stdin.write(b"t,alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3,x_1,y_1,z_1,note\n")
    for row in rows[:3]:
        proc.stdin.write(row.encode())
    proc.stdin.flush()
    assert proc.stdout.readline().startswith(b"t,fx_1")  # the header, then two estimates, live
    assert proc.stdout.readline() and proc.stdout.readline()
    proc.stdout.close()
    # One more sample: its estimate is the first write after the reader left, so the estimator
    # must stop there. Had it gone on, it would sit waiting for the next sample and the wait
    # below would run out (a hang guard, not a race).
    proc.stdin.write(rows[3].encode())
    proc.stdin.flush()
    code = proc.wait(timeout=120)
    assert code != 0, "exit 0 although the estimates were not read"


def test_print_config_shows_every_key_and_a_config_files_values(cli, tmp_path):
    try:
        import tomllib
    except ModuleNotFoundError:  # Python < 3.11
        import tomli as tomllib
    config = tmp_path / "observer.toml"
    config.write_text('position_noise = 0.3e-3\nmodel_uncertainty = 0.02\nmethod = "kpcs"\n')
    defaults = tomllib.loads(run(cli, "estimate", "--print-config").stdout)
    given = tomllib.loads(run(cli, "estimate", "--print-config", "--config", str(config)).stdout)
    options = ctrforce.ObserverOptions()
    for key in ("position_noise", "model_uncertainty", "omega_F", "innovation_gate", "theta"):
        assert defaults[key] == pytest.approx(getattr(options, key)), key
    assert set(given) == set(defaults) and len(defaults) > 30  # every observer and PCS key
    assert given["position_noise"] == 0.3e-3 and given["model_uncertainty"] == 0.02 and given["method"] == "kpcs"
    assert {k: v for k, v in given.items() if k not in ("position_noise", "model_uncertainty", "method")} == {
        k: v for k, v in defaults.items() if k not in ("position_noise", "model_uncertainty", "method")
    }


def test_a_config_file_reaches_the_estimator(cli, table2_path, tip_log, tmp_path):
    t, q, tips = tip_log
    log = tmp_path / "log.csv"
    write_log(log, t[:20], q[:20], tips[:20])
    config = tmp_path / "observer.toml"
    config.write_text("position_noise = 0.3e-3\n")
    out = tmp_path / "est.csv"
    p = estimate(cli, table2_path, log, "--config", str(config), "--out", str(out))
    assert p.returncode == 0, p.stderr
    header, data = read_csv(out.read_text())
    assert np.all(data[:, header.index("noise_1")] == 0.3e-3)  # held, not learned


def test_implausible_sensors_are_warned_about_and_the_checks_can_be_turned_off(cli, table2_path, tip_log, tmp_path):
    t, q, tips = tip_log
    far = tips[:12].copy()
    far[9:] += [2.0, 0.0, 0.0]  # from sample 9 on, 2 m away: a wrong frame or unit, and a jump
    log = tmp_path / "log.csv"
    write_log(log, t[:12], q[:12], far)
    p = estimate(cli, table2_path, log, "--out", str(tmp_path / "a.csv"))
    assert p.returncode == 0, p.stderr
    warnings = [ln for ln in p.stderr.splitlines() if ln.startswith("warning: ")]
    assert warnings and all(f"{log}:" in w and "sample" in w for w in warnings[:10]), p.stderr
    assert any("moved" in w or "jump" in w for w in warnings) and any("from the estimated robot" in w for w in warnings)
    quiet = estimate(
        cli,
        table2_path,
        log,
        "--out",
        str(tmp_path / "b.csv"),
        "--warn-distance",
        "0",
        "--warn-jump",
        "0",
    )
    assert quiet.returncode == 0 and "warning" not in quiet.stderr, quiet.stderr


def test_several_forces_from_as_many_sensors(cli, table2_path, tmp_path):
    log, out = tmp_path / "log.csv", tmp_path / "est.csv"
    scenario = ctrforce.data_dir() / "scenarios" / "paper_distributed_3.toml"
    sim = tmp_path / "scenario.toml"
    sim.write_text(scenario.read_text().replace("samples = 400", "samples = 40"))
    assert run(cli, "simulate", "--robot", table2_path, "--scenario", str(sim), "--out", str(log)).returncode == 0
    p = estimate(
        cli,
        table2_path,
        log,
        "--sensors",
        "0.3333333333,0.6666666667,1",
        "--forces",
        "3",
        "--out",
        str(out),
    )
    assert p.returncode == 0, p.stderr
    header, data = read_csv(out.read_text())
    assert [h for h in header if h.startswith("fx_")] == ["fx_1", "fx_2", "fx_3"]
    assert data.shape[0] == 40 and read_csv.status.count("ok") == 40
    true = np.loadtxt(log, delimiter=",", skiprows=1, usecols=range(len(open(log).readline().split(","))))
    names = open(log).readline().strip().split(",")
    resultant = sum(data[-1, header.index(f"fy_{k}")] for k in (1, 2, 3))
    # the resultant, not each force (equivalent force sets); 30 %: a regression guard, not a target
    assert resultant == pytest.approx(true[-1, names.index("true_fy")], rel=0.3)


def test_session_warns_as_estimate_does(table2_path, tip_log):
    # The warnings of `ctrforce estimate` from a per-sample loop (ctrforce live's): a sensor far
    # from the estimated robot and one that jumped, named with the sample; dropouts are not
    # implausible; 0 turns a check off.
    t, q, tips = tip_log
    robot = ctrforce.load_robot(table2_path)
    session = ctrforce.EstimatorSession(ctrforce.Estimator(robot, [1.0], [1.0]), "tracker", 5.0, 0.5)
    for k in range(3):
        session.step(t[k], ctrforce.Actuation.from_q(q[k]), tips[k][None, :])
        assert session.warnings == []
    session.step(t[3], ctrforce.Actuation.from_q(q[3]), tips[3][None, :] + [2.0, 0.0, 0.0])
    far = [w.message for w in session.warnings]
    assert [w.sample for w in session.warnings] == [4, 4]
    assert len(far) == 2 and all(w.startswith("sensor 1 ") for w in far)
    assert "from the estimated robot (more than 5 robot lengths)" in far[0]
    assert "since the previous sample (more than 0.5 robot lengths)" in far[1]
    session.step(t[4], ctrforce.Actuation.from_q(q[4]), np.full((1, 3), np.nan))
    assert session.warnings == [] and session.estimator.samples == 5  # a dropout: predicted, no warning
    off = ctrforce.EstimatorSession(ctrforce.Estimator(robot, [1.0], [1.0]), "tracker", 0.0, 0.0)
    off.step(t[0], ctrforce.Actuation.from_q(q[0]), tips[0][None, :] + 5.0)
    assert off.warnings == []
    with pytest.raises(ctrforce.InputError, match=r"measured: expected an array of shape \(1, 3\)"):
        session.step(t[5], ctrforce.Actuation.from_q(q[5]), np.zeros((2, 3)))
    with pytest.raises(ctrforce.InputError, match="tracker:12: sample 6: time"):
        session.step(0.0, ctrforce.Actuation.from_q(q[5]), tips[5][None, :], line=12)
    with pytest.raises(ctrforce.InputError, match="must be >= 0"):
        ctrforce.EstimatorSession(ctrforce.Estimator(robot, [1.0], [1.0]), warn_jump=-1.0)
