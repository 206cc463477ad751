import ast
import re
import subprocess

import numpy as np

import ctrforce


def run(cli, *args, stdin=None):
    return subprocess.run([cli, *args], capture_output=True, text=True, input=stdin, timeout=120)


def test_shape_to_stdout_matches_python(cli, table2_path):
    p = run(
        cli,
        "shape",
        "--robot",
        table2_path,
        "--alpha",
        "0.785398163397,0,0",
        "--beta",
        "0.2,0.12,0.06",
        "--tip-force",
        "0,0.02,0",
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert lines[0] == "s,x,y,z"
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert data[0, 0] == 0 and abs(data[-1, 0] - 0.2) < 1e-12
    assert np.all(np.diff(data[:, 0]) <= 1e-3 + 1e-12)
    solver = ctrforce.CosseratSolver(ctrforce.load_robot(table2_path))
    res = solver.solve(
        ctrforce.Actuation([0.785398163397, 0, 0], [0.2, 0.12, 0.06]), ctrforce.Loads.tip([0, 0.02, 0], 0.2)
    )
    assert np.allclose(data[-1, 1:], res.tip_position, atol=1e-9)
    assert p.stderr.startswith("tip [m]:")


def test_shape_to_file_and_point_and_distributed_forces(cli, table2_path, tmp_path):
    out = tmp_path / "shape.csv"
    p = run(
        cli,
        "shape",
        "--robot",
        table2_path,
        "--alpha",
        "0,0,0",
        "--beta",
        "0.2,0.12,0.06",
        "--point-force",
        "0.1,0,0.01,0",
        "--point-force",
        "0.15,0.01,0,0",
        "--distributed-force",
        "0.05,0.2,0,0,-0.05",
        "--out",
        str(out),
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("tip [m]:")
    assert out.read_text().startswith("s,x,y,z\n")
    # The loads reached the solver as given (s, then the force; s0, s1, then the force per
    # length): the same shape from the Python API, and not the one with the values swapped.
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    q = ctrforce.Actuation([0, 0, 0], [0.2, 0.12, 0.06])
    loads = ctrforce.Loads().add_point_force(0.1, [0, 0.01, 0]).add_point_force(0.15, [0.01, 0, 0])
    loads.add_distributed_force(0.05, 0.2, [0, 0, -0.05])
    solver = ctrforce.CosseratSolver(ctrforce.load_robot(table2_path))
    assert np.allclose(data[-1, 1:], solver.solve(q, loads).tip_position, atol=1e-9)
    swapped = ctrforce.Loads().add_point_force(0.15, [0, 0.01, 0]).add_point_force(0.1, [0.01, 0, 0])
    swapped.add_distributed_force(0.05, 0.2, [0, 0, -0.05])
    assert np.linalg.norm(data[-1, 1:] - solver.solve(q, swapped).tip_position) > 1e-4


def one_line_error(p):
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("error: ")
    return lines[0]


def test_shape_errors(cli, table2_path, tmp_path):
    assert "cannot open file" in one_line_error(
        run(cli, "shape", "--robot", "/no/such.toml", "--alpha", "0", "--beta", "0.1")
    )
    assert "--alpha: expected 3 values, got 2" in one_line_error(
        run(cli, "shape", "--robot", table2_path, "--alpha", "0,0", "--beta", "0.2,0.12,0.06")
    )
    assert "beta_2 = 0.25 exceeds" in one_line_error(
        run(cli, "shape", "--robot", table2_path, "--alpha", "0,0,0", "--beta", "0.2,0.25,0.06")
    )
    assert "--tip-force: 'x' is not a number" in one_line_error(
        run(cli, "shape", "--robot", table2_path, "--alpha", "0,0,0", "--beta", "0.2,0.12,0.06", "--tip-force", "0,x,0")
    )
    bad = tmp_path / "bad.toml"
    bad.write_text("[[tube]]\nouter_diameter = 1e-3\n")
    assert f"{bad}: tube 1: missing key 'inner_diameter'" in one_line_error(
        run(cli, "shape", "--robot", str(bad), "--alpha", "0", "--beta", "0.1")
    )
    assert one_line_error(run(cli, "shape", "--robot", table2_path))  # missing required options
    assert one_line_error(run(cli, "frobnicate"))


def test_help_and_version(cli):
    p = run(cli, "shape", "--help")
    assert p.returncode == 0 and "--tip-force" in p.stdout
    p = run(cli, "--version")
    assert p.returncode == 0 and ctrforce.__version__ in p.stdout


def _test_units(root):
    """The text of every Python test function and every corpus case."""
    units = []
    for path in (root / "tests" / "python").glob("test_*.py"):
        source = path.read_text()
        lines = source.splitlines()
        for node in ast.parse(source).body:
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                units.append("\n".join(lines[node.lineno - 1 : node.end_lineno]))
    units += [p.read_text() for p in (root / "tests" / "corpus").glob("*.toml")]
    return units


def test_every_option_of_every_command_appears_in_a_test(cli, root):
    """A guard: each option a command's --help defines is named by a test of that command (a test
    function or corpus case that names both). The commands and options come from the help
    texts, so a new option needs its test."""
    top = run(cli, "--help").stdout
    commands = re.findall(r"^  ([a-z]+) {2,}", top.split("Subcommands:")[1], flags=re.M)
    assert len(commands) >= 10, top
    units = _test_units(root)
    missing = {}
    for command in commands:
        p = run(cli, command, "--help")
        assert p.returncode == 0, (command, p.stderr)
        defined = re.findall(r"^\s+(?:-\w, ?)?(--[a-z][a-z0-9-]*[a-z0-9])", p.stdout, flags=re.M)
        options = set(defined) - {"--help"}
        assert options, command
        absent = sorted(
            o
            for o in options
            if not any(re.search(re.escape(o) + r"(?![a-z0-9-])", u) and re.search(rf"\b{command}\b", u) for u in units)
        )
        if absent:
            missing[command] = absent
    assert not missing, f"options no test of their command names: {missing}"


def test_shape_models_agree_and_pcc_is_unloaded(cli, table2_path):
    common = ["shape", "--robot", table2_path, "--alpha", "0.785398163397,0,0", "--beta", "0.2,0.12,0.06"]
    tips = {}
    for model in ("cosserat", "pcs"):
        p = run(cli, *common, "--tip-force", "0,0.02,0", "--model", model)
        assert p.returncode == 0, p.stderr
        tips[model] = np.array([float(v) for v in p.stdout.strip().splitlines()[-1].split(",")[1:]])
    assert np.linalg.norm(tips["pcs"] - tips["cosserat"]) < 0.005 * 0.2  # default h: within 0.5 % of beta_1
    p = run(cli, *common, "--model", "pcc")
    assert p.returncode == 0, p.stderr
    pcc_tip = np.array([float(v) for v in p.stdout.strip().splitlines()[-1].split(",")[1:]])
    robot = ctrforce.load_robot(table2_path)
    assert np.allclose(
        pcc_tip, ctrforce.pcc_shape(robot, ctrforce.Actuation([0.785398163397, 0, 0], [0.2, 0.12, 0.06])).tip, atol=1e-9
    )
    assert "pcc is the unloaded" in one_line_error(run(cli, *common, "--model", "pcc", "--tip-force", "0,0.02,0"))
    assert "distributed forces are not supported" in one_line_error(
        run(cli, *common, "--model", "pcs", "--distributed-force", "0,0.2,0,0.1,0")
    )


def test_directories_unknown_commands_and_resource_limits(cli, table2_path, tmp_path):
    p = run(cli, "shape", "--robot", str(tmp_path), "--alpha", "0", "--beta", "0.1")
    assert p.returncode != 0 and f"{tmp_path}: is a directory, not a file" in p.stderr
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(tmp_path))
    assert p.returncode != 0 and f"{tmp_path}: is a directory, not a file" in p.stderr
    p = run(cli, "shap")
    assert p.returncode == 2 and "shap" in p.stderr and "commands: shape, estimate, simulate, demo" in p.stderr
    p = run(cli, "--bogus")
    assert p.returncode == 2 and "--bogus" in p.stderr
    p = run(cli)
    assert p.returncode == 2 and "a command is required: shape, estimate," in p.stderr and "view, study (" in p.stderr
    log = tmp_path / "log.csv"
    log.write_text(
        "t,alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3,x_1,y_1,z_1\n"
        "0,0,0,0,0.2,0.12,0.06,0.03,0,0.18\n0.01,0,0,0,0.2,0.12,0.06,0.03,0,0.18\n"
    )
    p = run(cli, "estimate", "--robot", table2_path, "--log", str(log), "--forces", "1000")
    assert p.returncode != 0 and "1000 force locations (at most 64 are supported)" in p.stderr


def test_the_clis_python_commands_are_the_python_parsers(cli):
    # One command table in C++ (apps/main.cpp); the commands it hands to Python are the ones
    # the Python parser knows, and each names its optional-dependency group.
    import argparse

    from ctrforce import cli as pycli

    listed = run(cli, "--help").stdout
    python_commands = set(re.findall(r"^\s+(\w+)\s+.*\(Python; ctrforce \1 --help\)", listed, re.M))
    sub = next(a for a in pycli.parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert python_commands == set(sub.choices), (python_commands, set(sub.choices))
    extras = {name: p.get_default("extra") for name, p in sub.choices.items()}
    assert extras == {
        "calibrate": "calibrate",
        "sweep": "calibrate",
        "live": "live",
        "replay": "live",
        "view": "view",
        "study": "study",
    }
