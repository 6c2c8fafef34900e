"""The config package's imports: its modules never import the package's ``__init__`` (which
re-exports them), and the config and the execution layer depend one way only (execution on
config), counting imports inside functions too."""

from __future__ import annotations

import ast
from pathlib import Path

from .conftest import REPO


def imported_modules(path: Path, package: str) -> set[str]:
    """Absolute names of the modules ``path`` imports, at any depth of its code (``package``: the
    package its relative imports start from); ``from X import name`` counts X and X.name (name may
    be a submodule)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            parts = package.split(".")
            base = ".".join(parts[: len(parts) - node.level + 1]) if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            found |= {module} | {f"{module}.{alias.name}" for alias in node.names}
    return found


def package_imports(root: Path, package: str) -> dict[str, set[str]]:
    """File name -> modules it imports, for every module of ``package`` under ``root`` (a module
    file ``package.py`` counts as the package)."""
    folder = root.joinpath(*package.split("."))
    if folder.is_dir():
        return {str(f.relative_to(root)): imported_modules(f, package) for f in sorted(folder.glob("*.py"))}
    file = folder.with_suffix(".py")
    return {str(file.relative_to(root)): imported_modules(file, package.rpartition(".")[0])}


def test_config_modules_do_not_import_the_package_init():
    for name, modules in package_imports(REPO, "hybridstab.config").items():
        assert "hybridstab.config" not in modules, f"{name} imports hybridstab.config (its __init__)"


def test_config_does_not_import_the_execution_layer():
    for name, modules in package_imports(REPO, "hybridstab.config").items():
        upward = sorted(m for m in modules if m == "hybridstab.execution" or m.startswith("hybridstab.execution."))
        assert not upward, f"{name} imports {upward}"


def test_config_does_not_import_the_equilibrium_check_from_outside():
    """The load-time equilibrium check is the config's own module, not a module above it."""
    for name, modules in package_imports(REPO, "hybridstab.config").items():
        assert "hybridstab.equilibria" not in modules, f"{name} imports hybridstab.equilibria"
