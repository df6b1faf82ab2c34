"""Architecture rules: the pure core imports no web, database or I/O code."""

from __future__ import annotations

import ast
from pathlib import Path

from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[1]
PURE_PACKAGES = ("domain", "humans", "planning", "policies", "episodes")
# standard-library modules that do I/O or talk to the outside world
IO_MODULES = {"os", "pathlib", "io", "socket", "subprocess", "sqlite3", "shutil", "tempfile",
              "urllib", "http", "asyncio", "requests", "pickle", "shelve", "glob", "logging"}


def test_import_linter_contracts_hold() -> None:
    assert lint_imports(config_filename=str(ROOT / "pyproject.toml")) == 0


def pure_sources() -> list[Path]:
    files = [p for pkg in PURE_PACKAGES for p in (ROOT / "backend" / pkg).rglob("*.py")]
    assert files, "the pure packages should contain code"
    return files


def io_uses(source: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] in IO_MODULES]
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.split(".")[0] in IO_MODULES:
                found.append(node.module)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in {"open", "input", "print"}):
            found.append(f"{node.func.id}()")
    return found


def test_pure_packages_do_no_io() -> None:
    offenders = {str(p.relative_to(ROOT)): uses for p in pure_sources()
                 if (uses := io_uses(p.read_text()))}
    assert offenders == {}


def test_io_detector_catches_io() -> None:
    assert io_uses("import os\nfrom pathlib import Path\nopen('x')\n") == [
        "os", "pathlib", "open()"]
    assert io_uses("import random\nfrom dataclasses import dataclass\n") == []
