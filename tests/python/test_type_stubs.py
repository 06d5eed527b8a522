"""The package is typed: flexspace/_core.pyi sits beside the compiled module (generated at build
time by pybind11-stubgen, or the checked-in copy), parses, and declares the bound API with the
docstrings (shapes, units) of the binding; py.typed ships (PEP 561)."""

import ast
import inspect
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
