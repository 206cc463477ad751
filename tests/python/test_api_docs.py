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


def _documented_entry_points(root):
    """(name, object) of every function and class the API reference page documents (`::: X`,
    a module's functions, or its `members:` list, named module.member)."""
    import importlib

    page = (root / "docs" / "reference" / "python.md").read_text()
    out = []
    for m in re.finditer(r"^::: (ctrforce(?:\.\w+)*)\n((?:    .*\n)*)", page, flags=re.M):
        path, opts = m.group(1), m.group(2)
        parent, _, attr = path.rpartition(".")
        try:
            obj = importlib.import_module(path)
        except ImportError:
            obj = getattr(importlib.import_module(parent), attr)
        if not inspect.ismodule(obj):
            out.append((attr, obj))
            continue
        members = re.search(r"members: \[(.*)\]", opts)
        names = [n.strip() for n in members.group(1).split(",")] if members else vars(obj)
        for n in names:
            v = getattr(obj, n)
            if not n.startswith("_") and (inspect.isfunction(v) or inspect.isclass(v)):
                if members or getattr(v, "__module__", "") == obj.__name__:
                    out.append((f"{attr}.{n}", v))
    return out


def _is_called(obj):
    """A function, or a core type a user constructs (an options struct, a robot, a solver); not a
    result type, an enum, an error or a Python result dataclass, which a test meets as values."""
    if not inspect.isclass(obj):
        return True
    if obj.__module__ != "ctrforce._core" or issubclass(obj, BaseException) or hasattr(obj, "__members__"):
        return False
    try:
        obj()
    except TypeError as e:
        return "No constructor defined" not in str(e)
    return True


def test_every_documented_entry_point_is_used_by_a_test(root):
    """A guard: each function and constructible class of the API reference is called by a test
    (result types, enums and errors are met as values); the docs' own tests do not count."""
    skip = {"test_api_docs.py", "test_docs.py"}
    text = "\n".join(p.read_text() for p in (root / "tests" / "python").glob("*.py") if p.name not in skip)
    entries = _documented_entry_points(root)
    assert len(entries) > 50, len(entries)
    called = [name for name, obj in entries if _is_called(obj)]
    assert len(called) > 30, called

    def call(name):  # a module's member as module.name(, a package name not as another's method
        return re.escape(name) + r"\(" if "." in name else rf"(?<![\w.]){re.escape(name)}\(|ctrforce\.{name}\("

    missing = [name for name in called if not re.search(call(name), text)]
    assert not missing, f"documented, used by no test: {missing}"
