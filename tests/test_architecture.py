"""The house rules, checked over the source's syntax trees (every import, also those inside
functions): who may import whom, stages only through their public faces, and module and
function sizes (docs/ARCHITECTURE.md)."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gmpctl"

#: The packages a package may import (data flows one way: core <- metrics <- stages <-
#: eval/play <- cli). A stage reaches an upstream stage's model through that stage's face.
ALLOWED: dict[str, set[str]] = {
    "core": set(),
    "metrics": {"core"},
    "retarget": {"core", "metrics"},
    "prior": {"core", "metrics"},
    "command": {"core", "metrics", "prior"},
    "locomotion": {"core", "metrics", "prior", "command"},
    "evaluate": {"core", "metrics"},
    "play": {"core", "metrics", "prior", "command", "locomotion"},
    "cli": {"core", "metrics", "retarget", "prior", "command", "locomotion", "evaluate", "play"},
}
#: Packages whose modules others may import directly (the foundations); every other
#: package is a stage, imported from outside only as ``from gmpctl.<stage> import name``.
OPEN = {"core", "metrics"}

#: Modules over the size limit, with the length they may not grow past (a module leaves
#: this list when it is split; today none is over).
MAX_LINES = 400
OVERSIZED: dict[str, int] = {}
MAX_FUNCTION_LINES = 60
LONG_FUNCTIONS: dict[tuple[str, str], int] = {}


def _modules() -> list[Path]:
    return sorted(SRC.rglob("*.py"))


def _rel(path: Path) -> str:
    return str(path.relative_to(SRC))


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every ``gmpctl`` import in ``path``."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
    return [(n, m) for n, m in out if m == "gmpctl" or m.startswith("gmpctl.")]


def test_every_package_has_its_rules() -> None:
    packages = {p.name for p in SRC.iterdir() if (p / "__init__.py").is_file()}
    assert packages == set(ALLOWED)


def test_packages_import_only_what_they_may_and_stages_only_through_their_faces() -> None:
    problems = []
    for path in _modules():
        parts = path.relative_to(SRC).parts
        if len(parts) == 1:  # gmpctl/__init__.py, __main__.py
            continue
        own = parts[0]
        for line, module in _imports(path):
            names = module.split(".")
            if len(names) < 2:
                continue
            target = names[1]
            if target == own:
                continue
            where = f"{_rel(path)}:{line} imports {module}"
            if target not in ALLOWED[own]:
                problems.append(f"{where}: {own} may not depend on {target}")
            elif target not in OPEN and len(names) > 2:
                problems.append(f"{where}: import {target}'s face, `from gmpctl.{target} import`")
    assert problems == []


@pytest.mark.parametrize("stage", sorted(set(ALLOWED) - OPEN - {"cli"}))
def test_each_face_names_what_its_modules_define(stage: str) -> None:
    package = importlib.import_module(f"gmpctl.{stage}")
    face = package._FACE
    assert sorted(face) == sorted(package.__all__)
    submodules = {p.stem for p in (SRC / stage).glob("*.py")}
    assert not set(face) & submodules  # a loaded submodule would shadow the face's name
    for name, module in face.items():
        assert getattr(importlib.import_module(f"gmpctl.{stage}.{module}"), name) is getattr(
            package, name
        )


def test_modules_stay_within_the_size_limit() -> None:
    over = {}
    for path in _modules():
        n = len(path.read_text().splitlines())
        limit = OVERSIZED.get(_rel(path), MAX_LINES)
        if n > limit:
            over[_rel(path)] = (n, limit)
    assert over == {}
    for rel in OVERSIZED:  # split ones leave the list
        assert (SRC / rel).is_file() and len((SRC / rel).read_text().splitlines()) > MAX_LINES, rel


def test_functions_stay_within_the_size_limit() -> None:
    over = {}
    for path in _modules():
        rel = _rel(path)
        if rel.startswith("cli/"):  # typer signatures list every option
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                limit = LONG_FUNCTIONS.get((rel, node.name), MAX_FUNCTION_LINES)
                if n > limit:
                    over[(rel, node.name)] = (n, limit)
    assert over == {}
