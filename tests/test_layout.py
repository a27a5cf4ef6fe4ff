"""The floor plan holds (docs/DESIGN.md): no import cycle, every import in the direction
its package's rule allows, no package crowded, no module shadowed by a function."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MAX_MODULES = 13  # modules at a package's top level (about a dozen)


def _modules() -> dict[str, Path]:
    out = {}
    for top in ("core", "app"):
        for p in (ROOT / top).rglob("*.py"):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


MODULES = _modules()


def imports_of(name: str, path: Path, modules=MODULES) -> set[str]:
    """The project modules ``name`` imports, anywhere in it (inside functions too):
    ``from pkg import sub`` counts as importing the submodule, not the package."""
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom):
            if n.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[:len(base) - (n.level - 1)]
                target = ".".join(base + ([n.module] if n.module else []))
            else:
                target = n.module or ""
            subs = [a.name for a in n.names if f"{target}.{a.name}" in modules]
            out.update(f"{target}.{a}" for a in subs)
            if target in modules and len(subs) < len(n.names):
                out.add(target)
        elif isinstance(n, ast.Import):
            out.update(a.name for a in n.names if a.name in modules)
    out.discard(name)
    return out


GRAPH = {m: imports_of(m, p) for m, p in MODULES.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_imports_itself_back_through_others():
    assert cycles(GRAPH) == []


def _in(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


RULES = [  # (importer, what it must not import, why)
    ("core", "app", "core is pure numerics: app depends on core, never the reverse"),
    ("core.physics", "core.params", "the kernel's blocks take arrays, not parameter objects"),
    ("core.physics", "core.simulation", "the kernel's blocks know nothing of their Python face"),
    ("core.physics", "core.analysis", "the loop does not depend on its analyses"),
    ("core.physics", "core.studies", "the loop does not depend on the study engine"),
    ("app.live", "app.gui", "the engine runs without a GUI"),
    ("app.live", "app.web", "the engine runs without a web edge"),
    ("app.live", "app.reports", "nothing live imports an offline report"),
    ("app.gui", "app.reports", "the GUI imports no report writer"),
    ("app.web", "app.reports", "nothing live imports an offline report"),
    ("app.web", "app.gui", "the web edge serves the API without the viser GUI"),
]


@pytest.mark.parametrize("importer,forbidden,why", RULES)
def test_imports_go_the_way_the_floor_plan_says(importer, forbidden, why):
    bad = sorted(f"{m} -> {t}" for m, ts in GRAPH.items() if _in(m, importer)
                 for t in ts if _in(t, forbidden))
    assert not bad, f"{why}: {bad}"


def test_the_installed_package_imports_no_harness():
    offenders = [m for m, p in MODULES.items() if m.startswith("app")
                 and any(isinstance(n, (ast.Import, ast.ImportFrom)) and
                         ((getattr(n, "module", None) or "").startswith("tools") or
                          any(a.name.startswith("tools") for a in n.names))
                         for n in ast.walk(ast.parse(p.read_text())))]
    assert not offenders
    assert not (ROOT / "app" / "launch.py").exists()


def test_no_package_holds_more_than_about_a_dozen_modules():
    for init in list((ROOT / "core").rglob("__init__.py")) + list((ROOT / "app").rglob("__init__.py")):
        mods = [p for p in init.parent.glob("*.py") if p.name not in ("__init__.py", "__main__.py")]
        assert len(mods) <= MAX_MODULES, f"{init.parent.relative_to(ROOT)}: {len(mods)} modules"


def test_no_module_is_shadowed_by_an_attribute_of_its_package():
    for pkg_name in sorted(m for m, p in MODULES.items() if p.name == "__init__.py"):
        pkg = importlib.import_module(pkg_name)
        for info in pkgutil.iter_modules(pkg.__path__):
            full = f"{pkg_name}.{info.name}"
            if info.name == "__main__":
                continue
            mod = importlib.import_module(full)
            if hasattr(pkg, info.name):
                assert getattr(pkg, info.name) is mod, f"{pkg_name}.{info.name} is not the module {full}"
