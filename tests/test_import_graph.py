"""The package's import graph: no cycles, and no import from a lower layer to a higher one.

Every ``import`` and ``from ... import`` in ``hybridstab/`` counts, at module level and inside
functions alike (a lazy import is still a dependency). A package's ``__init__`` is a module of
its own; that importing ``a.b`` runs ``a/__init__`` first is not counted as ``a.b`` depending
on ``a``.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "hybridstab"

#: the layers, lowest first: a module may import modules of its own layer or of lower layers.
#: A module is in the layer of the longest prefix listed.
LAYERS: tuple[tuple[str, ...], ...] = (
    # records and small utilities that import nothing above them (the package itself only
    # lends its version; io.atomic, io.kernelfs and io.identity are file-system primitives)
    ("hybridstab", "hybridstab.errors", "hybridstab.outcomes", "hybridstab.points", "hybridstab.names",
     "hybridstab.jit", "hybridstab.numba_inlining", "hybridstab.orbits", "hybridstab.excerpts", "hybridstab.display",
     "hybridstab.sincos_coefficients", "hybridstab.io.atomic", "hybridstab.io.kernelfs", "hybridstab.io.identity"),
    # the numerics, each a library of its own (io.netcdf: the result files' names and layout,
    # which configs are checked against)
    ("hybridstab.plants", "hybridstab.kernel", "hybridstab.design", "hybridstab.sampling", "hybridstab.attractors",
     "hybridstab.refine", "hybridstab.io.netcdf"),
    # the experiment as data
    ("hybridstab.config",),
    # the experiment as numbers: kernel arrays, initial conditions, one recorded trajectory
    ("hybridstab.problem", "hybridstab.initial_conditions", "hybridstab.trajectory"),
    # running tiles; the result record
    ("hybridstab.execution", "hybridstab.result"),
    # files and figures; checked user arguments
    ("hybridstab.io", "hybridstab.plots", "hybridstab.arguments"),
    # the survey driver and its sinks
    ("hybridstab.surveys",),
    # what the commands do
    ("hybridstab.workflows",),
    # the synthesis of a safety net: searches over designs, each judged by a survey, checked by verify
    ("hybridstab.synthesis",),
    # the Python API
    ("hybridstab.api", "hybridstab.__main__"),
)


def layer_of(module: str) -> int:
    """The index in :data:`LAYERS` of the longest prefix of ``module`` listed there (the top
    package ``hybridstab`` stands only for itself: every module needs a layer of its own)."""
    best, depth = None, -1
    for k, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            below = module.startswith(prefix + ".") and prefix != "hybridstab"
            if (module == prefix or below) and prefix.count(".") > depth:
                best, depth = k, prefix.count(".")
    assert best is not None, f"{module} is in no layer of LAYERS"
    return best


def module_files() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imported_modules(module: str, path: Path, modules: set[str]) -> set[str]:
    """The hybridstab modules ``module`` imports: ``from P import name`` depends on the module
    ``P.name`` when there is one, else on ``P`` (``name`` is then an attribute of P)."""
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            for alias in node.names:
                names.add(f"{prefix}.{alias.name}" if f"{prefix}.{alias.name}" in modules else prefix)
    found = set()
    for name in names:
        while name not in modules and "." in name:
            name = name.rsplit(".", 1)[0]
        if name in modules and name != module and name.split(".")[0] == "hybridstab":
            found.add(name)
    return found


def import_graph() -> dict[str, set[str]]:
    files = module_files()
    return {module: imported_modules(module, path, set(files)) for module, path in files.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_walk_finds_imports_at_module_level_and_inside_functions(tmp_path):
    """The walk's own check, on a made-up package: a lazy import inside a function is an edge,
    ``from P import name`` names the submodule when there is one."""
    (tmp_path / "hybridstab" / "sub").mkdir(parents=True)
    (tmp_path / "hybridstab" / "__init__.py").write_text("")
    (tmp_path / "hybridstab" / "a.py").write_text("def f():\n    from .sub import b\n")
    (tmp_path / "hybridstab" / "sub" / "__init__.py").write_text("")
    (tmp_path / "hybridstab" / "sub" / "b.py").write_text("from ..a import f\n")
    modules = {"hybridstab", "hybridstab.a", "hybridstab.sub", "hybridstab.sub.b"}
    root = tmp_path / "hybridstab"
    assert imported_modules("hybridstab.a", root / "a.py", modules) == {"hybridstab.sub.b"}
    assert imported_modules("hybridstab.sub.b", root / "sub" / "b.py", modules) == {"hybridstab.a"}
    assert cycles({"hybridstab.a": {"hybridstab.sub.b"}, "hybridstab.sub.b": {"hybridstab.a"}}) == [
        ["hybridstab.a", "hybridstab.sub.b"]]


def test_the_package_has_no_import_cycle():
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_no_module_imports_from_a_higher_layer():
    graph = import_graph()
    upward = sorted(f"{m} (layer {layer_of(m)}) imports {d} (layer {layer_of(d)})"
                    for m, deps in graph.items() for d in deps if layer_of(d) > layer_of(m))
    assert not upward, "\n".join(upward)
