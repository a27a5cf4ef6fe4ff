"""Every public object of core and app says what it is (numpydoc-style house rule, as in
python-control), and the core functions that implement a paper equation cite it."""

import importlib
import inspect
import pkgutil
import re

import pytest

import app
import core

PACKAGES = (core, app)


def _modules():
    for pkg in PACKAGES:
        yield pkg
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            yield importlib.import_module(info.name)


def _public(mod):
    """(name, object) of the functions and classes a module defines and does not hide."""
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
            continue
        if inspect.isclass(obj) or inspect.isfunction(obj) or hasattr(obj, "py_func"):
            yield name, obj


def _doc(obj):
    f = getattr(obj, "py_func", obj)  # numba dispatchers keep the function's docstring
    return inspect.getdoc(f) or ""


MODULES = list(_modules())


@pytest.mark.parametrize("mod", MODULES, ids=lambda m: m.__name__)
def test_every_module_has_a_docstring(mod):
    assert (mod.__doc__ or "").strip(), f"{mod.__name__} has no module docstring"


@pytest.mark.parametrize("mod", MODULES, ids=lambda m: m.__name__)
def test_every_public_function_class_and_method_is_documented(mod):
    missing = []
    for name, obj in _public(mod):
        if not _doc(obj).strip():
            missing.append(name)
        if inspect.isclass(obj):
            for mname, m in vars(obj).items():
                if mname.startswith("_") or not (inspect.isfunction(m) or isinstance(m, property)):
                    continue
                if not (inspect.getdoc(m.fget if isinstance(m, property) else m) or "").strip():
                    missing.append(f"{name}.{mname}")
    assert not missing, f"{mod.__name__}: undocumented {missing}"


# The functions that implement an equation of the paper, and the equation they must cite.
EQUATIONS = {
    "core.physics.controller.desired_accelerations": ("32", "33"),
    "core.physics.controller.error_roots": ("27", "28"),
    "core.physics.filters.abg_step": ("34", "37"),
    "core.physics.filters.check_alpha_beta_gamma": ("40", "42"),
    "core.physics.observers.observer_step": None,  # its module states eqs. 5-9
    "core.physics.observers.estimate_forces": ("9",),
    "core.physics.plant.acceleration": ("1", "6"),
    "core.physics.plant.motor_force": ("8",),
    "core.paper.motion_control.snr": ("43",),
}


@pytest.mark.parametrize("path", sorted(EQUATIONS))
def test_equation_functions_cite_their_equation(path):
    mod_name, name = path.rsplit(".", 1)
    mod = importlib.import_module(mod_name)
    doc = _doc(getattr(mod, name))
    wanted = EQUATIONS[path] or ()
    text = doc if wanted else (mod.__doc__ or "")
    for eq in wanted or ("5", "9"):
        assert re.search(rf"(eqs?\.\s*\(?[\d\s,()-]*\b{eq}\b|\({eq}\))", text), \
            f"{path} does not cite eq. {eq}: {text[:120]!r}"
