"""The package's shape: no import cycle, no public function hiding its module, one engine switch."""

import ast
import importlib
import inspect
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import bridges as br

PACKAGE = Path(br.__file__).resolve().parent
PUBLIC_NAMESPACES = ("bridges", "bridges.fits", "bridges.stats", "bridges.imaging",
                     "bridges.shaking", "bridges.datasets", "bridges.paths", "bridges.plot",
                     "bridges.views", "bridges.ensemble", "bridges.paper.results",
                     "bridges.reports", "bridges.interactive", "bridges.paper.fidelity",
                     "bridges.paper.experiment", "bridges.paper.alpha_vs_z",
                     "bridges.paper.identification")


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}
# Every module's syntax tree, parsed once for the import graph and the third-party imports.
TREES = {name: ast.parse(path.read_text(encoding="utf-8")) for name, path in MODULES.items()}


def _ancestors(name: str) -> list[str]:
    """The packages that hold module ``name``, outermost first."""
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def _imports(name: str) -> set[str]:
    """Modules of the package that ``name`` imports anywhere in its source (also inside
    functions): ``from a import b`` counts as ``a.b`` when that is a module, else as ``a``;
    and the packages that hold them, whose ``__init__`` an import runs first, but for those
    that hold ``name`` too (initialised before ``name`` itself)."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(TREES[name]):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            for alias in node.names:
                target = f"{base}.{alias.name}"
                found.add(target if target in MODULES else base)
    found = {target for target in found if target in MODULES}
    found |= {package for target in found for package in _ancestors(target)}
    return found - {name, *_ancestors(name)}


GRAPH = {name: _imports(name) for name in MODULES}


def _reaches(start: str, goal: str) -> bool:
    seen, stack = set(), list(GRAPH[start])
    while stack:
        name = stack.pop()
        if name == goal:
            return True
        if name not in seen:
            seen.add(name)
            stack.extend(GRAPH[name])
    return False


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_imports_one_that_imports_it_back(name):
    back = sorted(target for target in GRAPH[name] if _reaches(target, name))
    assert not back, f"{name} imports {back}, which import {name} back"


def test_the_import_graph_sees_the_edges_it_should():
    # A check of the check: known edges are found, including a package's own submodules.
    assert "bridges._packing" in GRAPH["bridges._contacts"]
    assert "bridges._contacts" in GRAPH["bridges._supports"]
    assert "bridges.shaking._simulate" in GRAPH["bridges.shaking"]
    assert "bridges._contacts" not in GRAPH["bridges._packing"]
    # an import of a module runs its package's __init__ first: an edge to the package too
    assert "bridges.imaging" in GRAPH["bridges._reference.imaging"]
    assert "bridges.imaging" not in GRAPH["bridges.imaging._segment"]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_module_imports_on_its_own(name):
    # A fresh interpreter per module (about a second each, hence slow): an order-dependent
    # import, one that works only because another module was imported first, fails here.
    result = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def _public_functions():
    for namespace in PUBLIC_NAMESPACES:
        module = importlib.import_module(namespace)
        for attribute in getattr(module, "__all__", ()):
            value = getattr(module, attribute)
            if inspect.isfunction(value) or inspect.isclass(value):
                yield namespace, attribute, value


@pytest.mark.parametrize("namespace, name, value", list(_public_functions()),
                         ids=lambda item: item if isinstance(item, str) else "")
def test_no_public_function_hides_its_module(namespace, name, value):
    home = value.__module__
    assert home.rpartition(".")[2] != name, f"{namespace}.{name} lives in a module of its name"
    # Implementations live in private modules; the public namespace only re-exports them.
    assert any(part.startswith("_") for part in home.split(".")[1:]) or home == namespace


def test_no_public_name_is_both_a_module_and_a_function():
    for namespace in PUBLIC_NAMESPACES:
        module = importlib.import_module(namespace)
        for attribute in getattr(module, "__all__", ()):
            child = f"{namespace}.{attribute}"
            if child in MODULES:
                assert inspect.ismodule(getattr(module, attribute)), child


ORACLES = "bridges._reference"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if not n.startswith(ORACLES)))
def test_no_library_module_imports_an_oracle(name):
    """The references of bridges._reference are the tests' oracles, written apart from the
    kernels they check: only the tests and benchmarks import them (engine="python" runs the
    kernels uncompiled, bridges._engine)."""
    assert not [t for t in GRAPH[name] if t == ORACLES or t.startswith(f"{ORACLES}.")], name


def test_kernel_modules_have_their_reference_beside_the_others():
    references = {path.stem for path in (PACKAGE / "_reference").glob("*.py")}
    assert {"bridges", "shaking", "imaging"} <= references
    assert not [path for path in PACKAGE.rglob("*reference*.py") if "_reference" not in path.parts]


def test_tol_is_keyword_only_in_every_public_function():
    """The contact tolerance sets every bridge statistic: no call may pass it by position."""
    positional = []
    for info in pkgutil.walk_packages(br.__path__, prefix="bridges."):
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name, None)
            functions = [obj] if inspect.isfunction(obj) else (
                [v for k, v in vars(obj).items() if inspect.isfunction(v) and not
                 k.startswith("_")] if inspect.isclass(obj) else [])
            for function in functions:
                parameter = inspect.signature(function).parameters.get("tol")
                if parameter is not None and parameter.kind is not parameter.KEYWORD_ONLY:
                    positional.append(f"{info.name}.{name}.{function.__name__}")
    assert not positional, f"tol is positional in {sorted(set(positional))}"


def _reach(start: str) -> set[str]:
    seen, stack = set(), list(GRAPH[start])
    while stack:
        name = stack.pop()
        if name not in seen:
            seen.add(name)
            stack.extend(GRAPH[name])
    return seen


def _third_party(name: str) -> set[str]:
    """Top-level names of the outside packages module ``name`` imports anywhere."""
    found = set()
    for node in ast.walk(TREES[name]):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found - {"bridges"}


LIBRARY = sorted(name for name in MODULES if not name.startswith("bridges.paper"))


@pytest.mark.parametrize("name", LIBRARY)
def test_the_library_never_imports_the_paper_harness(name):
    """What a user points at their own data stands without the reproduction of one paper."""
    assert not [t for t in GRAPH[name] if t.startswith("bridges.paper")], name


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n.startswith("bridges.imaging")))
def test_segmentation_does_not_import_the_simulation(name):
    reached = _reach(name)
    assert not [t for t in reached if t == "bridges.ensemble" or t.startswith("bridges.shaking")]


# Modules that draw: the panels, the 3D viewer that takes their colours, and the user's
# report, which is a page of figures. Analysis modules return data.
DRAWING = {"bridges.plot", "bridges._viewer", "bridges._user_report"}


@pytest.mark.parametrize("name", LIBRARY)
def test_only_the_drawing_modules_import_matplotlib(name):
    if name not in DRAWING:
        assert "matplotlib" not in _third_party(name) and "mpl_toolkits" not in \
            _third_party(name), f"{name} draws: move it to bridges.plot"
