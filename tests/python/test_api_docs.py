"""The public Python API documents itself: every class, function, method and field has a
docstring, signatures and reprs are readable (no `<... object at 0x...>`), and the generated
type stubs (pybind11-stubgen, at build time) cover the extension."""

import ast
import inspect
import pathlib
import re

import pytest

import ctrforce
import ctrforce.testing
from ctrforce import _core

# pybind11's own members of every enum and class: documented by pybind11, not by us.
PYBIND11_OWN = {"name", "value"}


def _public_members(cls):
    for name, member in vars(cls).items():
        if name.startswith("_") or name in PYBIND11_OWN:
            continue
        if inspect.isclass(member) or isinstance(member, cls):  # nested classes, enum values
            continue
        yield name, member


def _doc_body(obj):
    """The docstring without pybind11's generated signature lines."""
    doc = inspect.getdoc(obj) or ""
    lines = [ln for ln in doc.splitlines() if ln.strip()]
    name = getattr(obj, "__name__", "")
    sig = [ln for ln in lines if name and (ln.startswith(name + "(") or re.match(r"^\d+\. \w+\(", ln))]
    overloads = [ln for ln in lines if ln.startswith("Overloaded function")]
    return [ln for ln in lines if ln not in sig and ln not in overloads]


def _core_classes():
    for name in dir(_core):
        obj = getattr(_core, name)
        if inspect.isclass(obj) and not name.startswith("_") and obj.__module__.startswith("ctrforce"):
            yield name, obj
    for name in dir(_core.testing):
        obj = getattr(_core.testing, name)
        if inspect.isclass(obj) and not name.startswith("_"):
            yield "testing." + name, obj


def test_every_exported_name_has_a_docstring():
    missing = [n for n in ctrforce.__all__ if not (inspect.getdoc(getattr(ctrforce, n)) or "").strip()]
    assert not missing


@pytest.mark.parametrize("name,cls", list(_core_classes()), ids=[n for n, _ in _core_classes()])
def test_class_members_have_docstrings(name, cls):
    assert (cls.__doc__ or "").strip(), f"{name} has no docstring"
    missing = []
    for member_name, member in _public_members(cls):
        documented = (member.__doc__ or "").strip() if isinstance(member, property) else _doc_body(member)
        if not documented:
            missing.append(member_name)
    assert not missing, f"{name}: no docstring for {missing}"


def test_module_functions_have_docstrings():
    for mod in (_core, _core.testing):
        missing = [
            n
            for n in dir(mod)
            if not n.startswith("_") and inspect.isroutine(getattr(mod, n)) and not _doc_body(getattr(mod, n))
        ]
        assert not missing, f"{mod.__name__}: {missing}"


def test_python_modules_document_their_functions():
    import ctrforce.calibration
    import ctrforce.cli
    import ctrforce.engine
    import ctrforce.igtl
    import ctrforce.live
    import ctrforce.plot
    import ctrforce.replay
    import ctrforce.report
    import ctrforce.study
    import ctrforce.study.plots
    import ctrforce.study.results
    import ctrforce.study.spec
    import ctrforce.study.tasks
    import ctrforce.sweep
    import ctrforce.tracking
    import ctrforce.view

    mods = (ctrforce.report, ctrforce.tracking, ctrforce.plot, ctrforce.testing, ctrforce.calibration, ctrforce.sweep)
    mods += (ctrforce.igtl, ctrforce.live, ctrforce.replay, ctrforce.view, ctrforce.engine)
    mods += (ctrforce.study.spec, ctrforce.study.tasks, ctrforce.study.results, ctrforce.study.plots)
    for mod in mods + (ctrforce.cli,):
        missing = [
            n
            for n, f in vars(mod).items()
            if not n.startswith("_") and inspect.isfunction(f) and f.__module__ == mod.__name__ and not f.__doc__
        ]
        assert not missing, f"{mod.__name__}: {missing}"


def test_signatures_and_reprs_are_readable():
    bad = []
    for name, cls in _core_classes():
        for member_name, member in list(vars(cls).items()):
            doc = getattr(member, "__doc__", None) or ""
            if " object at 0x" in doc:
                bad.append(f"{name}.{member_name}")
    for n in dir(_core):
        doc = getattr(getattr(_core, n), "__doc__", None) or ""
        if " object at 0x" in doc:
            bad.append(n)
    assert not bad
    for obj in (
        ctrforce.Loads(),
        ctrforce.ShapeOptions(),
        ctrforce.PcsOptions(),
        ctrforce.ObserverOptions(),
        ctrforce.CosseratOptions(),
        ctrforce.Actuation([0.0], [0.1]),
        ctrforce.testing.paper_table2_robot(),
    ):
        text = repr(obj)
        assert " object at 0x" not in text and text.startswith(type(obj).__name__ + "("), text


def test_type_stubs_cover_the_extension():
    stub = pathlib.Path(_core.__file__).parent / "_core" / "__init__.pyi"
    assert stub.exists(), f"{stub} missing: the build generates it with pybind11-stubgen"
    tree = ast.parse(stub.read_text())
    classes = {node.name for node in tree.body if isinstance(node, ast.ClassDef)}
    functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    for name in ctrforce.__all__:
        obj = getattr(ctrforce, name)
        if getattr(obj, "__module__", "") != "ctrforce._core":
            continue
        assert name in (classes | functions), f"{name} missing from {stub}"
    assert (stub.parent / "testing.pyi").exists()
