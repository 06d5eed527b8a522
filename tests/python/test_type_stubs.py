"""The package is typed: flexspace/_core.pyi sits beside the compiled module (generated at build
time by pybind11-stubgen, or the checked-in copy), parses, and declares the bound API with the
docstrings (shapes, units) of the binding; py.typed ships (PEP 561)."""

import ast
import inspect
import os
from importlib import resources
from pathlib import Path

import pytest
from flexspace import _core


@pytest.fixture(scope="module")
def stub():
    path = Path(_core.__file__).with_name("_core.pyi")
    assert path.is_file(), f"no stub beside {_core.__file__}"
    return ast.parse(path.read_text(), filename=str(path))


def test_py_typed_ships():
    assert (resources.files("flexspace") / "py.typed").is_file()


def test_stub_declares_the_bound_classes_and_methods(stub):
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    functions = {n.name for n in stub.body if isinstance(n, ast.FunctionDef)}
    for name in ("PlantCore", "ClosedLoop", "Controller", "ControllerConfig", "SimulationConfig", "RbfNetwork"):
        assert name in classes, name
    methods = {n.name for n in classes["PlantCore"].body if isinstance(n, ast.FunctionDef)}
    assert {"mass_matrix", "bias_forces", "forward_dynamics", "step", "modal_analysis"} <= methods
    assert {"run_batch", "shape_function", "validation_error"} <= functions
    for name in classes:  # nothing in the stub that the module lacks
        assert hasattr(_core, name), f"stale stub: {name}"


def test_every_bound_method_has_a_docstring_with_its_shapes():
    missing = []
    for cname, cls in vars(_core).items():
        if not inspect.isclass(cls) or cname.startswith("_"):
            continue
        for mname, member in vars(cls).items():
            if mname.startswith("_") and mname != "__init__" or isinstance(member, property):
                continue
            if not callable(member) or cname == "ShapeFamily":
                continue
            text = (member.__doc__ or "").strip().splitlines()
            if not any(line.strip() for line in text[1:]):  # pybind11's first line is the signature
                missing.append(f"{cname}.{mname}")
    assert not missing, f"bound methods without a docstring: {missing}"
    for method in ("mass_matrix", "bias_forces", "forward_dynamics", "reduced_dynamics", "step"):
        doc = getattr(_core.PlantCore, method).__doc__
        assert "(n_dof" in doc or "(3" in doc, method
        assert "[" in doc.split("\n", 1)[1], f"{method}: no units"


def test_every_bound_property_has_a_docstring():
    missing = [
        f"{cname}.{pname}"
        for cname, cls in vars(_core).items()
        if inspect.isclass(cls) and cname != "ShapeFamily"  # enum members come from pybind11
        for pname, member in vars(cls).items()
        if isinstance(member, property) and not pname.startswith("_") and not (member.__doc__ or "").strip()
    ]
    assert not missing, f"bound properties without a docstring: {missing}"


def _stub_names(tree: ast.Module) -> set[str]:
    """Every class, function, method and attribute the stub declares, as "Class.member" or "name"."""
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        if isinstance(node, ast.ClassDef):
            for member in node.body:
                if isinstance(member, ast.FunctionDef) and (
                    not member.name.startswith("_") or member.name == "__init__"
                ):
                    names.add(f"{node.name}.{member.name}")
                elif isinstance(member, ast.AnnAssign) and isinstance(member.target, ast.Name):
                    names.add(f"{node.name}.{member.target.id}")
    return names


def _module_names() -> set[str]:
    """Every public class, function, method and property of the compiled module."""
    names = set()
    for name, obj in vars(_core).items():
        if name.startswith("_"):
            continue
        if inspect.isclass(obj):
            names.add(name)
            for member_name, member in vars(obj).items():
                if member_name.startswith("_") and member_name != "__init__":
                    continue
                if isinstance(member, property) or callable(member):
                    names.add(f"{name}.{member_name}")
        elif callable(obj):
            names.add(name)
    return names


@pytest.mark.parametrize(
    "where",
    [
        pytest.param(Path(__file__).resolve().parents[2] / "python" / "bindings" / "_core.pyi", id="checked-in"),
        pytest.param(Path(_core.__file__).with_name("_core.pyi"), id="installed"),
    ],
)
def test_stub_and_module_declare_the_same_names(where):
    # Both directions: a binding added without refreshing the stub fails here as much as a stale one.
    declared = _stub_names(ast.parse(where.read_text(), filename=str(where)))
    bound = _module_names()
    # enum values and pybind11's own members of enums are the generator's business
    enum_members = {n for n in declared ^ bound if n.split(".")[0] == "ShapeFamily"}
    missing, stale = sorted(bound - declared - enum_members), sorted(declared - bound - enum_members)
    assert not missing, f"{where}: bound but not in the stub (run the flexspace_update_stub target): {missing}"
    assert not stale, f"{where}: in the stub but not bound: {stale}"


def test_checked_in_stub_is_what_the_generator_makes_of_the_built_module(tmp_path):
    # The generator imports flexspace._core through a stand-in package (as the build does), so
    # flexspace/__init__.py is not needed; any difference, a signature or a docstring, fails.
    stubgen = pytest.importorskip("pybind11_stubgen")
    import shutil
    import subprocess
    import sys

    package = tmp_path / "pkg" / "flexspace"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    shutil.copy(_core.__file__, package)
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "pkg")}
    subprocess.run(
        [sys.executable, "-m", stubgen.__name__, "flexspace._core", "-o", str(tmp_path / "out")],
        check=True,
        env=env,
        capture_output=True,
    )
    generated = (tmp_path / "out" / "flexspace" / "_core.pyi").read_text()
    checked_in = Path(__file__).resolve().parents[2] / "python" / "bindings" / "_core.pyi"
    assert generated == checked_in.read_text(), (
        "python/bindings/_core.pyi differs from the built module: run "
        "`cmake --build build/py --target flexspace_update_stub`"
    )
