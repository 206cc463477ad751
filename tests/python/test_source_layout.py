"""The source layout (docs/reference/layout.md): the C++ headers in layered folders with one
umbrella each, and the Python modules in layers, no include or import running back up."""

import ast
import re

# The C++ layers in order: a header includes only its own folder and the folders before it.
CPP_LAYERS = ["core", "schema", "solver", "pcs", "cosserat", "estimator", "simulation", "io"]
# The Python layers: a module imports only its own layer and the layers before it. The package
# root re-exports the bound core and the calibration (layer 1).
PY_LAYERS = [
    {"_core", "_csv", "engine", "igtl", "metrics", "plot", "testing"},
    {"__init__", "calibration", "tracking", "sweep"},
    {"live", "replay", "view", "report", "study"},
    {"cli", "__main__"},
]
INCLUDE_RE = re.compile(r'^#include "ctrforce/([^"]+)"', re.M)


def _cpp_layer(rel):
    """The layer of a header given by its path under include/ctrforce ('pcs/model.hpp' or the
    umbrella 'pcs.hpp')."""
    folder = rel.split("/")[0].removesuffix(".hpp")
    return CPP_LAYERS.index(folder)


def test_at_most_eight_headers_at_the_top_each_an_umbrella_named_after_its_folder(root):
    include = root / "include" / "ctrforce"
    top = sorted(p.name for p in include.glob("*.hpp"))
    assert len(top) <= 8, top
    folders = {p.name for p in include.iterdir() if p.is_dir()}
    assert set(CPP_LAYERS) == folders, folders
    for name in top:
        if name == "ctrforce.hpp":
            continue
        folder = name.removesuffix(".hpp")
        assert folder in folders, f"{name}: an umbrella without a folder"
        for inc in INCLUDE_RE.findall((include / name).read_text()):
            assert inc.startswith(folder + "/"), f"{name} includes {inc}, outside its folder"
    umbrella = INCLUDE_RE.findall((include / "ctrforce.hpp").read_text())
    for folder in folders:
        assert f"{folder}.hpp" in umbrella or any(u.startswith(folder + "/") for u in umbrella), folder


def test_no_header_includes_a_later_layer(root):
    include = root / "include" / "ctrforce"
    offenders = []
    for path in sorted(include.rglob("*.hpp")):
        rel = path.relative_to(include).as_posix()
        if rel == "ctrforce.hpp":
            continue
        for inc in INCLUDE_RE.findall(path.read_text()):
            if _cpp_layer(inc) > _cpp_layer(rel):
                offenders.append(f"{rel} -> {inc}")
    assert not offenders, offenders


def _py_layer(module):
    return next(i for i, layer in enumerate(PY_LAYERS) if module in layer)


def _imports(path, package_dir):
    """The package modules a Python file imports (top-level names under ctrforce)."""
    tree = ast.parse(path.read_text())
    depth = len(path.relative_to(package_dir).parts) - 1  # 1 inside study/
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if node.module and node.module.split(".")[0] == "ctrforce":
                    parts = node.module.split(".")
                    names.add(parts[1] if len(parts) > 1 else "__init__")
            elif node.level > depth:
                # `from . import x` at the top, `from .. import x` in study/: names of the package
                names.update([node.module.split(".")[0]] if node.module else [a.name.split(".")[0] for a in node.names])
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "ctrforce":
                    names.add(parts[1] if len(parts) > 1 else "__init__")
    return names


def test_no_python_module_imports_a_later_layer(root):
    package_dir = root / "python" / "ctrforce"
    offenders = []
    for path in sorted(package_dir.rglob("*.py")):
        rel = path.relative_to(package_dir)
        module = rel.parts[0].removesuffix(".py")
        own = _py_layer(module)
        for name in _imports(path, package_dir):
            if name in {p for layer in PY_LAYERS for p in layer} and _py_layer(name) > own:
                offenders.append(f"{rel} -> {name}")
    assert not offenders, offenders


def test_python_functions_and_classes_a_reader_can_hold(root):
    # STYLE: no Python function over 80 lines, no class over 250 (a new method or output is one
    # more small type behind an existing interface).
    long = []
    for path in sorted((root / "python" / "ctrforce").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            limit = 250 if isinstance(node, ast.ClassDef) else 80
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > limit:
                    long.append(f"{path.relative_to(root)}: {node.name} has {lines} lines (at most {limit})")
    assert not long, "\n".join(long)


def _braced_length(lines, i):
    """Lines from `i` to the brace closing the first one opened there (0: a declaration)."""
    depth, opened = 0, False
    for j in range(i, len(lines)):
        depth += lines[j].count("{") - lines[j].count("}")
        opened = opened or "{" in lines[j]
        if opened and depth <= 0:
            return j - i + 1
        if not opened and lines[j].rstrip().endswith(";"):
            return 0
    return 0


def test_cpp_types_a_reader_can_hold(root):
    # STYLE: no C++ type over 250 lines: its definition plus its members defined out of line.
    size = {}
    for path in sorted((root / "include" / "ctrforce").rglob("*.hpp")):
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            m = re.match(r"^(?:class|struct) (\w+)\b[^;]*$", line) or re.match(
                r"^(?:CTRFORCE_INLINE |inline )?[\w:<>,& *]*?\b(\w+)::~?\w+\(", line
            )
            if m:
                key = f"{path.relative_to(root)}: {m.group(1)}"
                size[key] = size.get(key, 0) + _braced_length(lines, i)
    long = [f"{k} has {v} lines (at most 250)" for k, v in size.items() if v > 250]
    assert not long, "\n".join(long)
    assert any(k.endswith(": IteratedKalman") and v > 100 for k, v in size.items())  # the count sees the classes
