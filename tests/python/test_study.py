"""ctrforce study: the spec, the engine (serial, a real local Dask cluster, a scheduler), failures
recorded, Parquet results, the placement winner, the CLI."""

import math
import os
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

import ctrforce
from ctrforce import engine, study


def spec_text(robot, **over):
    """A small study on `robot` (a path); `over` replaces top-level lines or whole tables."""
    parts = {
        "head": f'name = "small"\nrobot = "{robot}"\nseed = 7\nsamples = 30\nskip = 10\n',
        "configurations": '[configurations]\nsource = "random"\ncount = 3\n',
        "load": '[load]\ntype = "tip"\nmagnitude = { distribution = "uniform", low = 0.01, high = 0.03 }\n'
        'direction = "lateral"\n',
        "sensors": "[sensors]\nlayouts = [[1.0], [0.5, 1.0]]\n",
        "noise": "[noise]\nlevels_rms_3d = [0.0, 0.5e-3]\nseeds = 1\n",
        "method": '[[method]]\nname = "iekf"\n[[method]]\nname = "kpcs"\n',
    }
    parts.update(over)
    return "\n".join(v for v in parts.values() if v)


def rows_equal(a, b):
    """Row-for-row equality of two lists of dicts, NaN equal to NaN."""
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for k in x:
            u, v = x[k], y[k]
            if isinstance(u, float) and math.isnan(u):
                assert isinstance(v, float) and math.isnan(v), k
            else:
                assert u == v, (k, u, v)


@pytest.fixture(scope="module")
def small(table2_path):
    return study.parse_spec(spec_text(table2_path), "small.toml")


@pytest.fixture(scope="module")
def serial(small):
    return study.run(small, workers=0)


def test_spec_expands_every_combination(small, serial):
    assert small.task_count == 3 * 1 * 2 * 2 * 1
    assert small.run_count == 2 * small.task_count
    assert [r["run"] for r in serial.runs] == list(range(small.run_count))
    assert all(r["status"] == "ok" for r in serial.runs)
    # the load of a configuration is the same for every layout and noise level (a controlled comparison)
    by_cfg = {}
    for r in serial.runs:
        by_cfg.setdefault(r["configuration"], set()).add((r["load_x"], r["load_y"], r["load_z"]))
    assert all(len(v) == 1 for v in by_cfg.values())
    assert len({next(iter(v)) for v in by_cfg.values()}) == 3
    # lateral loads: perpendicular to the base z axis, magnitudes within the distribution
    for r in serial.runs:
        assert r["load_z"] == 0.0 and 0.01 <= r["load_magnitude"] <= 0.03
    # every run has its samples, scored figures are finite
    runs_with_samples = {s["run"] for s in serial.samples}
    assert runs_with_samples == set(range(small.run_count))
    assert len(serial.samples) == small.run_count * 30
    assert all(np.isfinite(r["force_error_pct"]) and np.isfinite(r["shape_error_pct"]) for r in serial.runs)
    # identifiability exists for the iekf only
    assert all(np.isfinite(r["identifiability"]) == (r["method"] == "iekf") for r in serial.runs)


def test_noise_free_round_trip_is_accurate(serial):
    """The study's figures against the truth it simulated: noise-free, the iekf with two sensors
    recovers the tip force to a few percent and the shape to a fraction of a percent of beta_1."""
    ok = [r for r in serial.runs if r["method"] == "iekf" and r["layout"] == "0.5,1" and r["noise_rms_3d_m"] == 0]
    assert len(ok) == 3
    assert np.median([r["force_error_pct"] for r in ok]) < 5.0
    assert max(r["shape_error_pct"] for r in ok) < 0.5


def test_cli_on_a_local_cluster_equals_serial_row_for_row(small, serial, cli, tmp_path):
    """`ctrforce study --workers 2`: a real local cluster of two processes, the same rows."""
    spec = tmp_path / "small.toml"
    spec.write_text(small.text)
    out = tmp_path / "res"
    p = subprocess.run(
        [cli, "study", "--spec", spec, "--out", out, "--workers", "2", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "on Dask, 2 worker process(es)" in p.stderr, p.stderr
    runs, samples = study.tables(serial)
    rows_equal(pq.read_table(out / "runs.parquet").to_pylist(), runs.to_pylist())
    rows_equal(pq.read_table(out / "samples.parquet").to_pylist(), samples.to_pylist())


def exit_on_two(item):
    """A task whose process dies (no exception, no cleanup) on item 2."""
    if item == 2:
        os._exit(3)
    return 10 * item


def test_a_worker_that_dies_under_a_task_is_an_outcome_not_the_end_of_the_run():
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    with engine.Engine(workers=2) as eng:
        out = eng.map(exit_on_two, range(5))
    assert [o.value for o in out if o.ok] == [0, 10, 30, 40]
    assert not out[2].ok and out[2].error.startswith("KilledWorker"), out[2].error


def test_existing_scheduler_equals_serial(small, serial, cli, tmp_path):
    """The CLI pointed at a running scheduler (a real local cluster started here)."""
    from distributed import LocalCluster

    spec = tmp_path / "small.toml"
    spec.write_text(small.text)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = tmp_path / "res"
        p = subprocess.run(
            [cli, "study", "--spec", str(spec), "--out", str(out), "--scheduler", cluster.scheduler_address],
            capture_output=True,
            text=True,
            timeout=600,
        )
    assert p.returncode == 0, p.stderr
    assert "Dask scheduler tcp://" in p.stderr
    runs = pq.read_table(out / "runs.parquet")
    rows_equal(runs.to_pylist(), study.tables(serial)[0].to_pylist())
    meta = runs.schema.metadata
    assert meta[b"ctrforce.version"].decode() == ctrforce.__version__
    assert meta[b"ctrforce.spec"].decode() == small.text
    assert len(pq.read_table(out / "samples.parquet")) == len(serial.samples)
    for name in ("summary.md", "error_vs_noise.png", "workspace.png", "observability.png", "layouts.png"):
        assert (out / name).stat().st_size > 0, name


def test_seed_decides_the_draws(table2_path, small, serial):
    again = study.run(small, workers=0)
    rows_equal(again.runs, serial.runs)
    other = study.run(study.parse_spec(spec_text(table2_path).replace("seed = 7", "seed = 8"), "s8"), workers=0)
    assert [r["load_x"] for r in other.runs] != [r["load_x"] for r in serial.runs]


def test_failed_task_is_recorded_not_lost(table2_path):
    """A 5 N tip load has no equilibrium the simulator finds: those runs are failed rows with
    the error; the others run; the study goes on; a broken task (the engine's guard) too."""
    text = spec_text(
        table2_path,
        configurations='[configurations]\nsource = "random"\ncount = 2\n',
        load='[load]\ntype = "tip"\nmagnitude = { distribution = "choice", values = [0.02, 5.0] }\ndraws = 2\n',
        sensors="[sensors]\nlayouts = [[1.0]]\n",
        noise="[noise]\nlevels_rms_3d = [0.0]\n",
        method='[[method]]\nname = "iekf"\n',
    )
    spec = study.parse_spec(text, "fail.toml")
    items = study.tasks(spec)
    heavy = [t["task"] for t in items if np.linalg.norm(t["load"]) > 0.5]
    assert heavy and len(heavy) < len(items), "the seed must draw both magnitudes"
    items[0] = {k: v for k, v in items[0].items() if k != "q"}  # a broken task
    with engine.Engine(workers=2) as eng:
        out = eng.map(study.run_task, items)
    assert not out[0].ok and "KeyError" in out[0].error
    for t, o in zip(items[1:], out[1:]):
        assert o.ok
        (row,) = o.value["runs"]
        if t["task"] in heavy:
            if row["status"] == "failed":  # 5 N: the simulator finds no equilibrium
                assert "equilibri" in row["error"] and math.isnan(row["force_error_pct"]) and o.value["samples"] == []
        else:
            assert row["status"] == "ok" and row["error"] == ""
    failed_here = {t["task"] for t, o in zip(items[1:], out[1:]) if o.value["runs"][0]["status"] == "failed"}
    assert failed_here and len(failed_here) < len(items) - 1
    result = study.run(spec, workers=0)
    assert len(result.runs) == spec.run_count
    assert failed_here <= {r["task"] for r in result.failed} <= set(heavy)
    text = study.summary(result)
    assert "## Failed runs" in text and "equilibri" in text


def test_placement_ranks_layouts_and_writes_the_winner(table2_path, tmp_path):
    text = (
        spec_text(
            table2_path,
            head=f'kind = "placement"\nname = "place"\nrobot = "{table2_path}"\nseed = 3\nsamples = 30\nskip = 10\n',
            sensors="",
            noise="[noise]\nlevels_rms_3d = [0.5e-3]\n",
            method='[[method]]\nname = "iekf"\n',
        )
        + "[placement]\ncandidates = [0.3, 0.6, 1.0]\nsizes = [1, 2]\n"
    )
    spec = study.parse_spec(text, "place.toml")
    assert spec.layouts == [[0.3], [0.6], [1.0], [0.3, 0.6], [0.3, 1.0], [0.6, 1.0]]
    result = study.run(spec, workers=0)
    rank = result.ranking()
    errs = [r["force_error_pct"] for r in rank]
    assert errs == sorted(errs) and [r["rank"] for r in rank] == list(range(1, 7))
    written = study.write(result, tmp_path)
    assert tmp_path / "best_sensors.toml" in written
    block = (tmp_path / "best_sensors.toml").read_text()
    base = pathlib_text(table2_path).split("[[sensor]]")[0]
    robot = ctrforce.parse_robot_toml(base + block, "robot + best_sensors.toml")
    assert list(robot.sensor_fractions) == rank[0]["layout"]
    assert "ranked by median resultant force error" in (tmp_path / "summary.md").read_text()
    by_ident = study.parse_spec(text.replace("sizes = [1, 2]", 'sizes = [1, 2]\nrank_by = "identifiability"'), "p2")
    r2 = study.StudyResult(by_ident, result.runs, result.samples, 0.0, "reused").ranking()
    idents = [r["identifiability"] for r in r2]
    assert idents == sorted(idents, reverse=True)


def pathlib_text(path):
    import pathlib

    return pathlib.Path(path).read_text()


@pytest.mark.parametrize(
    "over, message",
    [
        ({"head": 'robot = "{robot}"\ncolour = "red"\n'}, "unknown key 'colour' in the top level"),
        ({"noise": "[noise]\nlevels_rms_3d = [0.0]\nseed = 3\n"}, "unknown key 'seed' in [noise]"),
        (
            {"load": '[load]\nmagnitude = { distribution = "gamma", shape = 2 }\n'},
            "load.magnitude.distribution = 'gamma'",
        ),
        (
            {"load": '[load]\nmagnitude = { distribution = "uniform", low = 0.05, high = 0.01 }\n'},
            "need 0 < low <= high",
        ),
        (
            {"load": '[load]\nmagnitude = { distribution = "normal", mean = 0.02 }\n'},
            "distribution 'normal' takes mean, std",
        ),
        ({"load": "[load]\nmagnitude = 0.02\ndirection = [0, 0, 0]\n"}, "load.direction = [0, 0, 0]"),
        ({"load": '[load]\ntype = "tip"\n'}, "missing key 'load.magnitude'"),
        (
            {
                "configurations": '[configurations]\nsource = "grid"\ncount = 4\nbeta_limits = [[0.05, 0.06], [0.08, 0.1], [0.11, 0.13]]\n'
            },
            "the grid has no ordered configuration",
        ),
        ({"configurations": '[configurations]\nsource = "random"\ncount = 0\n'}, "configurations.count = 0"),
        ({"configurations": '[configurations]\nsource = "sobol"\ncount = 4\n'}, "configurations.source = 'sobol'"),
        ({"sensors": "[sensors]\nlayouts = [[0.5, 1.5]]\n"}, "sensors.layouts[0] = [0.5, 1.5]"),
        ({"sensors": "[sensors]\nlayouts = []\n"}, "sensors.layouts = []"),
        ({"noise": "[noise]\nlevels_rms_3d = []\n"}, "noise.levels_rms_3d = []"),
        ({"method": '[[method]]\nname = "ukf"\n'}, "method[0]: name = 'ukf'"),
        ({"method": '[[method]]\nname = "iekf"\nposition_nose = 1e-3\n'}, "position_nose"),
        (
            {"head": 'robot = "{robot}"\nkind = "placement"\n', "sensors": "[sensors]\nlayouts = [[1.0]]\n"},
            "a placement study needs at least two layouts",
        ),
        ({"head": 'robot = "{robot}"\nsamples = 10\nskip = 20\n'}, "need 0 <= skip < samples"),
        ({"head": 'robot = "/nonexistent/robot.toml"\n'}, "robot:"),
        ({"head": 'robot = "{robot}"\nmismatch = 3\n'}, "[mismatch] must be a table"),
        ({"head": 'robot = "{robot}"\n[mismatch]\nlevels = [0.7]\n'}, "mismatch.levels = [0.7]"),
        ({"head": 'robot = "{robot}"\n[mismatch]\nparameters = ["length"]\n'}, "mismatch.parameters"),
        ({"head": 'robot = "{robot}"\ntell_noise = 1\n'}, "'tell_noise' = 1: expected bool"),
        (
            {"load": '[load]\nmagnitude = 0.02\nprofiles = ["sliding"]\n'},
            "load.profiles = ['sliding']",
        ),
        ({"load": '[load]\nmagnitude = 0.02\ndirection = ["lateral", "up"]\n'}, "load.direction"),
        ({"load": "[load]\nmagnitude = 0.02\nat = [0.5]\n"}, 'load.at: only for type = "point"'),
        ({"load": '[load]\ntype = "point"\nmagnitude = 0.02\nat = [0.5, 1.5]\n'}, "load.at = [0.5, 1.5]"),
        ({"load": '[load]\ntype = "point"\nmagnitude = 0.02\ns_end = 0.5\n'}, 'only for type = "distributed"'),
        (
            {"load": '[load]\ntype = "distributed"\nmagnitude = 0.1\nextents = [[0.6, 0.4]]\n'},
            "load.extents = [[0.6, 0.4]]",
        ),
        ({"method": '[[method]]\nname = "iekf"\nforces = "free:0"\n'}, "method[0]: forces: free:0 contacts"),
        ({"method": '[[method]]\nname = "kpcs"\nforces = "free"\n'}, "locate_forces"),
    ],
)
def test_spec_errors_name_the_key(table2_path, over, message):
    over = {k: v.replace("{robot}", table2_path) for k, v in over.items()}
    with pytest.raises(study.StudyError) as e:
        study.parse_spec(spec_text(table2_path, **over), "bad.toml")
    assert str(e.value).startswith("bad.toml") or "robot" in message
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_configuration_file_errors_name_the_line(table2_path, tmp_path):
    f = tmp_path / "q.csv"
    f.write_text("alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3\n0,0,0,0.2,0.12,0.06\n0,0,0,0.1,0.12,0.06\n")
    over = {"configurations": f'[configurations]\nsource = "file"\nfile = "{f}"\n'}
    with pytest.raises(study.StudyError, match=r"q.csv: line 3"):
        study.parse_spec(spec_text(table2_path, **over), "bad.toml")
    f.write_text("alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3\n")
    with pytest.raises(study.StudyError, match="an empty configuration set"):
        study.parse_spec(spec_text(table2_path, **over), "bad.toml")
    f.write_text("alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3\n0.1,0,0,0.2,0.12,0.06\n-0.1,0.2,0,0.19,0.13,0.06\n")
    spec = study.parse_spec(spec_text(table2_path, **over), "ok.toml")
    assert spec.configurations.shape == (2, 6)


def test_cli_errors_are_one_line(cli, tmp_path, table2_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(spec_text(table2_path, noise="[noise]\nlevels_rms_3d = [0.0]\nseed = 3\n"))
    p = subprocess.run([cli, "study", "--spec", str(bad), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode == 1 and p.stderr.count("\n") == 1 and "unknown key 'seed' in [noise]" in p.stderr
    good = tmp_path / "good.toml"
    good.write_text(spec_text(table2_path, configurations='[configurations]\nsource = "random"\ncount = 1\n'))
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    p = subprocess.run(
        [cli, "study", "--spec", str(good), "--out", str(blocker / "sub"), "--workers", "0", "--no-progress"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 1 and "cannot create the output folder" in p.stderr


def test_shipped_specs_parse(root):
    shipped = sorted(p.name for p in (root / "studies").glob("*.toml"))
    assert {"accuracy_table2.toml", "contact_location_table2.toml", "line_load_table2.toml"} <= set(shipped)
    for name in shipped:
        spec = study.load_spec(root / "studies" / name)
        assert spec.run_count > 0, name


def test_without_the_extra_the_command_says_what_to_install(root):
    import sys

    code = (
        "import sys; sys.modules['pyarrow'] = None; from ctrforce.cli import main; "
        f"sys.exit(main(['study', '--spec', {str(root / 'studies' / 'accuracy_table2.toml')!r}, '--out', 'x']))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    assert "ctrforce study needs pyarrow: pip install 'ctrforce[study]'" in p.stderr


def test_method_options_reach_the_estimator(table2_path):
    """Observer options in [[method]] tables, choices included, as ctrforce estimate --config
    takes them; the same method twice under two labels."""
    text = spec_text(
        table2_path,
        configurations='[configurations]\nsource = "random"\ncount = 1\n',
        sensors="[sensors]\nlayouts = [[1.0]]\n",
        noise="[noise]\nlevels_rms_3d = [0.5e-3]\n",
        method='[[method]]\nname = "iekf"\n[[method]]\nname = "iekf"\nlabel = "iekf, 5 mm"\nposition_noise = 5e-3\nforce_prior_std = 1e-3\n'
        '[[method]]\nname = "kpcs"\nlabel = "kpcs, dwell"\nswitching = "dwell"\npieces_per_section = 3\n',
    )
    result = study.run(study.parse_spec(text, "methods.toml"), workers=0)
    by = {r["method"]: r for r in result.runs}
    assert set(by) == {"iekf", "iekf, 5 mm", "kpcs, dwell"}
    assert all(r["status"] == "ok" for r in result.runs), [r["error"] for r in result.runs]
    # told 5 mm instead of the log's 0.29 mm per coordinate and a force scale of 1 mN, the
    # iekf's error bars are those of the prior: its options reached it
    std = {
        m: np.median([s["std_fx"] for s in result.samples if s["run"] == by[m]["run"]]) for m in ("iekf", "iekf, 5 mm")
    }
    assert std["iekf, 5 mm"] < 0.5 * std["iekf"]


def test_unreachable_scheduler_is_a_one_line_error(cli, root, tmp_path):
    p = subprocess.run(
        [cli, "study", "--spec", str(root / "studies" / "accuracy_table2.toml"), "--out", str(tmp_path / "o")]
        + ["--scheduler", "tcp://127.0.0.1:9", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 1
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("error: cannot start Dask on tcp://127.0.0.1:9"), p.stderr
    assert not (tmp_path / "o").exists()  # nothing written


def test_profiles_mismatch_and_nothing_told(table2_path):
    """Issue 25's axes: load profiles, a simulated robot off the given one, the noise not told;
    the summary's mismatch tables."""
    text = spec_text(
        table2_path,
        configurations='[configurations]\nsource = "random"\ncount = 1\n',
        load='[load]\ntype = "tip"\nmagnitude = { distribution = "loguniform", low = 0.02, high = 0.03 }\n'
        'direction = "oblique"\nprofiles = ["constant", "contact"]\n',
        sensors="[sensors]\nlayouts = [[1.0]]\n",
        noise="[noise]\nlevels_rms_3d = [0.5e-3]\n",
        method='[mismatch]\nlevels = [0.1]\nparameters = ["stiffness"]\n[[method]]\nname = "iekf"\n',
    )
    text = f"tell_noise = false\n{text}"  # a top-level key: before the first table
    spec = study.parse_spec(text, "axes.toml")
    assert spec.task_count == 2 * 2 and spec.mismatch == [("none", 0.0), ("stiffness", 0.1)]
    result = study.run(spec, workers=0)
    runs = {(r["profile"], r["mismatch_level"]): r for r in result.runs}
    assert set(runs) == {("constant", 0.0), ("constant", 0.1), ("contact", 0.0), ("contact", 0.1)}
    assert all(r["status"] == "ok" for r in result.runs)
    load = np.array([runs["constant", 0.0][f"load_{c}"] for c in "xyz"])
    assert 0.02 <= np.linalg.norm(load) <= 0.03
    assert abs(load[2]) == pytest.approx(np.linalg.norm(load[:2]))  # oblique: 45 deg from the lateral plane
    # the contact is on from 30 % to 80 % of the run
    contact = [r for r in result.samples if r["run"] == runs["contact", 0.0]["run"]]
    on = [np.linalg.norm([r["true_fx"], r["true_fy"], r["true_fz"]]) > 0 for r in contact]
    assert on.index(True) == 9 and len(on) - on[::-1].index(True) == 24
    # the stiffer truth: the nominal model needs larger forces for its shape (not told)
    stiff, nominal = runs["constant", 0.1], runs["constant", 0.0]
    assert stiff["force_error_pct"] > nominal["force_error_pct"]
    md = study.summary(result)
    assert "## By model mismatch and load profile" in md and "stiffness +10 %" in md


def test_the_model_floor_is_the_given_robots_own_fit(table2_path):
    """The model floor against two references: a stiffness off by e scales every force the
    nominal model needs by 1 / (1 + e) (the equilibrium is K^-1-linear in the load), and on a
    held, noise-free load the iekf converges to the same fit."""
    text = spec_text(
        table2_path,
        configurations='[configurations]\nsource = "random"\ncount = 1\n',
        load='[load]\ntype = "tip"\nmagnitude = 0.3\ndirection = "lateral"\n',
        sensors="[sensors]\nlayouts = [[1.0]]\n",
        noise="[noise]\nlevels_rms_3d = [0.0]\n",
        method='[mismatch]\nlevels = [0.1]\nparameters = ["stiffness"]\n[[method]]\nname = "iekf"\n',
    )
    spec = study.parse_spec(f"model_floor = true\n{text}", "floor.toml")
    result = study.run(spec, workers=0)
    runs = {r["mismatch_level"]: r for r in result.runs}
    assert all(r["status"] == "ok" for r in result.runs)
    exact, stiff = runs[0.0]["floor_force_error_pct"], runs[0.1]["floor_force_error_pct"]
    assert exact < 0.5  # the PCS model's own error against Cosserat, at a large load
    assert stiff == pytest.approx(100 * 0.1 / 1.1, abs=exact + 0.3)
    for r in result.runs:  # the iekf reaches the floor, no closer
        assert r["force_error_pct"] == pytest.approx(r["floor_force_error_pct"], abs=0.3)
    md = study.summary(result)
    assert "model floor (%)" in md and "above the floor (%)" in md
    with pytest.raises(study.StudyError, match="model_floor = true: only for tip loads"):
        study.parse_spec(f"model_floor = true\n{text}".replace('type = "tip"', 'type = "point"\nat = [0.5]'), "f.toml")


def test_contact_location_and_extent_are_axes(table2_path):
    """Issue 27: a point contact at several places (one grid axis), a method that locates it
    (forces = "free") against one at fixed points; a distributed load over several extents."""
    text = spec_text(
        table2_path,
        configurations='[configurations]\nsource = "random"\ncount = 1\n',
        load='[load]\ntype = "point"\nat = [0.5, 0.9]\nmagnitude = 0.06\ndirection = "lateral"\n',
        sensors="[sensors]\nlayouts = [[0.333333, 0.666667, 1.0]]\n",
        noise="[noise]\nlevels_rms_3d = [0.0]\n",
        method='[[method]]\nname = "iekf"\nlabel = "free"\nforces = "free"\n'
        '[[method]]\nname = "iekf"\nlabel = "thirds"\nforces = 3\n',
    )
    text = "samples = 60\n" + text.replace("samples = 30\n", "")
    spec = study.parse_spec(text, "contact.toml")
    assert spec.placements == [(0.5, 0.5), (0.9, 0.9)] and spec.task_count == 2
    result = study.run(spec, workers=0)
    assert all(r["status"] == "ok" for r in result.runs)
    runs = {(r["method"], r["load_s_begin"]): r for r in result.runs}
    for at in (0.5, 0.9):
        assert runs["free", at]["location_error_mm"] < 3.0
        assert runs["free", at]["force_error_pct"] < runs["thirds", at]["force_error_pct"]
        assert np.isnan(runs["thirds", at]["location_error_mm"])
    md = study.summary(result)
    assert "## By load placement" in md and "| free | 0.333333,0.666667,1 | 0.9 | 1 |" in md
    extents = spec_text(
        table2_path,
        load='[load]\ntype = "distributed"\nmagnitude = 0.1\nextents = [[0.3, 0.6], [0.5, 1.0]]\n',
    )
    spec = study.parse_spec(extents, "extents.toml")
    assert spec.placements == [(0.3, 0.6), (0.5, 1.0)]
    scenarios = [t["scenario"] for t in study.tasks(spec)[:2]]
    assert ctrforce.format_scenario_toml(scenarios[0]) != ctrforce.format_scenario_toml(scenarios[1])


def test_a_line_load_method_scores_its_centroid(table2_path):
    """Issue 27: a [[method]] with forces = "line" estimates a distributed load as a line load;
    its location_error_mm is its centroid's, against the load's middle."""
    text = spec_text(
        table2_path,
        configurations='[configurations]\nsource = "random"\ncount = 1\n',
        load='[load]\ntype = "distributed"\nmagnitude = 0.7\nextents = [[0.35, 0.75]]\n',
        sensors="[sensors]\nlayouts = [[0.333333, 0.666667, 1.0]]\n",
        noise="[noise]\nlevels_rms_3d = [0.0]\n",
        method='[[method]]\nname = "iekf"\nlabel = "line"\nforces = "line"\n'
        '[[method]]\nname = "iekf"\nlabel = "thirds"\nforces = 3\n',
    )
    text = "samples = 60\n" + text.replace("samples = 30\n", "")
    result = study.run(study.parse_spec(text, "line.toml"), workers=0)
    assert all(r["status"] == "ok" for r in result.runs)
    runs = {r["method"]: r for r in result.runs}
    assert runs["line"]["location_error_mm"] < 10.0
    assert np.isnan(runs["thirds"]["location_error_mm"])
    assert runs["line"]["force_error_pct"] < 30.0
    with pytest.raises(study.StudyError, match="line:0"):
        study.parse_spec(text.replace('forces = "line"', 'forces = "line:0"'), "line.toml")
