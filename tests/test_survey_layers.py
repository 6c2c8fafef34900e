"""Layers around the survey driver: the result record and the readers of stored results stand
below the survey machinery (no import of it, lazy ones inside functions included), and the in-memory
and the partial-file sink of the one driver give the same points."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from hybridstab.config import load_experiment
from hybridstab.surveys import run_survey, run_to_file

from .conftest import REPO

PACKAGE = REPO / "hybridstab"
DISK = REPO / "configs" / "examples" / "unit_disk_sample.yaml"


def imported_modules(path: Path, root: Path = REPO) -> set[str]:
    """Every module (and imported name) ``path`` imports, at the top or inside a function, as an
    absolute dotted name; ``root`` is the folder its package path counts from."""
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            found |= {module} | {f"{module}.{a.name}" for a in node.names}
    return found


def test_imported_modules_resolves_relative_and_lazy_imports(tmp_path):
    folder = tmp_path / "hybridstab" / "io"
    folder.mkdir(parents=True)
    (folder / "x.py").write_text("import numpy\nfrom ..plots.basin import f\nfrom . import lock\n"
                                 "def g():\n    from .results import write_result\n")
    names = imported_modules(folder / "x.py", tmp_path)
    assert {"numpy", "hybridstab.plots.basin", "hybridstab.io.lock", "hybridstab.io.results.write_result"} <= names


def test_the_result_record_imports_neither_io_nor_plots():
    """hybridstab/result.py is a plain record: saving, plotting and the xarray / pandas views are
    the API's (hybridstab.api.SurveyResult), so no import of io/ or plots/ hides in a method."""
    upward = {m for m in imported_modules(PACKAGE / "result.py")
              if m.startswith(("hybridstab.io", "hybridstab.plots", "hybridstab.surveys", "hybridstab.workflows"))}
    assert not upward


def test_no_module_below_the_driver_imports_it():
    """io/, execution/, plots/, the result record and the initial conditions import nothing of
    hybridstab.surveys or hybridstab.workflows (lazy imports included)."""
    below = [PACKAGE / "result.py", PACKAGE / "initial_conditions.py", *sorted((PACKAGE / "io").glob("*.py")),
             *sorted((PACKAGE / "execution").glob("*.py")), *sorted((PACKAGE / "plots").glob("*.py"))]
    offenders = {str(p.relative_to(REPO)): sorted(m for m in imported_modules(p)
                                                  if m.startswith(("hybridstab.surveys", "hybridstab.workflows")))
                 for p in below}
    assert not {k: v for k, v in offenders.items() if v}


def test_reading_a_stored_result_does_not_load_the_survey_machinery(tmp_path):
    """A result file read back (io.results.open_survey: the grid rebuilt from its stored config)
    needs the initial conditions, not the driver, the backends or the kernel."""
    h5 = run_to_file(load_experiment(DISK, ["integrator.t_max=1.0", "sample.n=8"]), tmp_path / "d.h5").output
    script = ("import json, sys\nfrom hybridstab.io.results import open_survey\n"
              f"open_survey({str(h5)!r})\nprint(json.dumps(sorted(sys.modules)))\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    mods = set(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert "hybridstab.initial_conditions" in mods
    machinery = ("hybridstab.surveys", "hybridstab.execution.backends", "hybridstab.execution.tiles",
                 "hybridstab.kernel", "hybridstab.problem")
    assert not {m for m in mods if m.startswith(machinery)}


def test_both_sinks_of_the_driver_give_the_same_points_for_a_sample_in_rounds(tmp_path):
    """A sampled survey run to a precision (several rounds, each growing the sink) has the same
    per-point results and rounds in memory as through the partial file, at other tile sizes."""
    loaded = load_experiment(DISK, ["integrator.t_max=5.0", "sample.n=16", "sample.precision=0.001",
                                    "sample.n_max=64"])
    memory = run_survey(loaded, threads=1, tile_size=5)
    filed = run_to_file(loaded, tmp_path / "s.h5", threads=2, tile_size=64).result
    assert memory.sample_run.rounds == filed.sample_run.rounds == (16, 32, 64)
    for field, a in memory.points.items():
        np.testing.assert_array_equal(a, getattr(filed.points, field.name), err_msg=field.name)


def import_graph(package: Path = PACKAGE, root: Path = REPO) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (lazy imports included)."""
    modules = {}
    for path in package.rglob("*.py"):
        name = ".".join(path.relative_to(root).with_suffix("").parts).removesuffix(".__init__")
        modules[name] = path
    graph = {}
    for name, path in modules.items():
        deps = set()
        for imported in imported_modules(path, root):
            while imported and imported not in modules:
                imported = imported.rpartition(".")[0]
            if imported and imported not in (name, package.name):
                deps.add(imported)
        graph[name] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while not component or w != v:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
            if len(component) > 1:
                found.append(component)

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_cycles_finds_a_cycle_and_only_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(graph) == [{"a", "b", "c"}]


def test_no_import_cycle_runs_through_the_survey_layers():
    """The driver, its sinks, the initial conditions, the tiles and backends, the result record,
    the run workflow and the API are in no import cycle."""
    around = ("hybridstab.surveys", "hybridstab.initial_conditions", "hybridstab.execution", "hybridstab.result",
              "hybridstab.workflows.run", "hybridstab.api", "hybridstab.arguments")
    caught = [sorted(c) for c in cycles(import_graph()) if any(m.startswith(around) for m in c)]
    assert not caught
