import re

import matplotlib  # noqa: F401 -- a declared dependency (requirements-dev): missing, the run fails

import ctrforce.report as report


def test_report_at_reduced_size(tmp_path):
    assert report.main(["--out", str(tmp_path), "--quick"]) == 0
    for name in [
        "fig4_constant_tip",
        "fig4_distributed_3",
        "fig5_constant_tip",
        "fig8_distributed_3",
        "fig6_variable_tip",
        "fig7_constant_tip",
        "fig9_distributed_3",
        "fig9_distributed_15",
        "fig11_shapes",
        "fig12_tip_error",
        "fig14_force",
        "fig15_je",
    ]:
        png = tmp_path / f"{name}.png"
        assert png.exists() and png.stat().st_size > 5000, name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tmp_path / "report.md").read_text()
    assert "| constant tip force |" in md and "| distributed force, 15 sensors |" in md
    assert "| 1 | 20 g |" in md
    # The Fig. 15 question, answered per mass and method.
    assert "Does estimation halve J_e" in md and "- 20 g, kpcs (" in md and "- 20 g, iekf (" in md
    # The constant-tip-force rows carry the accuracy figures, for both methods.
    for method in ("kpcs", "iekf"):
        row = next(line for line in md.splitlines() if line.startswith(f"| constant tip force | {method} |"))
        pcc, shape, tip, force = (float(v) for v in re.findall(r"\|\s*([0-9.]+)", row)[:4])
        assert 25 < pcc < 35 and tip < 0.5 and force < 5, row
    assert "| tracking_contact_noisy | iekf |" in md and "positions + coil axis" in md
    # Issue 25: the defaults study against its targets, every method told nothing.
    assert "## At the defaults: the defaults study" in md and "### Table 2 three-tube robot" in md
    rows = [x for x in md.split("## At the defaults")[1].splitlines() if x.startswith("| iekf | ")]
    assert len(rows) == 1 and re.search(r"\| iekf \| [1-9]\d* \| [0-9.]+ \([0-9.]+\) \| \d+/\d+/\d+ \|", rows[0]), rows
    assert any(x.startswith("| kpcs | ") for x in md.split("## At the defaults")[1].splitlines())
    assert "model floor (%) | above the floor (%)" in md.split("## At the defaults")[1]
    assert "stopped" not in md  # no run stops on a hard sample
    # Issue 12: the experiment analogue again with a calibrated robot, known weight and estimates.
    assert "## The experiment analogue with a calibrated robot" in md
    assert re.search(
        r"\| 1 \| 20 g \| [0-9.]+ / [0-9.]+ \| [0-9.]+ / [0-9.]+ \| [0-9.]+ / [0-9.]+ \| [0-9.]+ / [0-9.]+ \|", md
    )
    # forces / sensors column: 1 / 1 for the tip force; 3 / 3 and 15 / 15 for the distributed loads
    # (regression: it printed the force count twice).
    for title, pair in [("constant tip force", "1 / 1"), ("distributed force, 15 sensors", "15 / 15")]:
        line = next(x for x in md.splitlines() if x.startswith(f"| {title} |"))
        assert f"| {pair} |" in line, line


def test_report_runs_are_the_same_on_a_local_cluster():
    """The report's experiment-analogue runs as engine tasks: 2 Dask workers give what the serial
    run gives, array for array."""
    import numpy as np

    import ctrforce
    from ctrforce import engine

    data = ctrforce.data_dir()
    table1 = ctrforce.load_robot(str(data / "robots" / "paper_table1.toml"))
    truth = report.perturbed(table1, 1.05)
    runs = [(1, 10), (2, 20)]
    serial = report.run_experiments(engine.Engine(workers=0), table1, truth, runs, data, quick=True)
    with engine.Engine(workers=2) as eng:
        parallel = report.run_experiments(eng, table1, truth, runs, data, quick=True)

    def same(a, b):
        if isinstance(a, dict):
            assert a.keys() == b.keys()
            for k in a:
                same(a[k], b[k])
        elif isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b

    for a, b in zip(serial, parallel):
        same(a, b)
    assert len(serial[0]["je_known"]) > 50
