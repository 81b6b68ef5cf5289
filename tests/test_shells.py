"""The shell/logic convention (docs/decisions/0142), read from the source.

An actor kind (a class of ``Actor``, ``Process``, ``Reflex``, ``MotorPlan`` or
``Executer``) is a thin shell; it lives only in its package's shell modules, named by the
EICA role of what they hold. Every other module is logic: it never imports the actor API
and takes time as an argument, so it is tested without a node. Each shell module imports
its logic from a logic module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the actor API: importing one of these makes a module a shell
ACTOR_API = {"Actor", "ActorContext", "Process", "Reflex", "MotorPlan", "Executer", "InputPort"}

#: package -> its shell modules (docs/decisions/0142 names what each holds)
SHELLS = {
    "actors/gaze": {"perception", "steering", "plans", "player"},
    "actors/robovie": {"executer"},
}
#: modules that drive shells without being logic: benchmarks start actors to time them
DRIVERS = {"bench"}
#: a package's declarations, shared by shells and logic alike
DECLARATIONS = {"topics", "messages", "errors", "components", "__init__", "_arrays"}


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), str(path))


def _kinds(tree: ast.Module) -> list[str]:
    """Classes in ``tree`` that are actor kinds (directly, or through a kind defined here)."""
    kinds: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            bases = {b.id if isinstance(b, ast.Name) else b.attr if isinstance(b, ast.Attribute)
                     else "" for b in node.bases}
            if bases & (ACTOR_API | kinds):
                kinds.add(node.name)
    return sorted(kinds)


def _actor_api_imports(tree: ast.Module) -> set[str]:
    return {a.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
            and (node.module or "").startswith("eica_async") for a in node.names} & ACTOR_API


def _modules(package: str) -> dict[str, Path]:
    return {p.stem: p for p in sorted((ROOT / package).glob("*.py"))}


@pytest.mark.parametrize("package", sorted(SHELLS))
def test_actor_kinds_live_only_in_shell_modules(package: str) -> None:
    found = {name: _kinds(_tree(p)) for name, p in _modules(package).items()}
    assert {n for n, kinds in found.items() if kinds} == SHELLS[package], found


@pytest.mark.parametrize("package", sorted(SHELLS))
def test_logic_modules_never_import_the_actor_api(package: str) -> None:
    offences = {name: _actor_api_imports(_tree(p)) for name, p in _modules(package).items()
                if name not in SHELLS[package] | DRIVERS}
    assert {n: api for n, api in offences.items() if api} == {}


@pytest.mark.parametrize("package", sorted(SHELLS))
def test_each_shell_imports_its_logic(package: str) -> None:
    logic = set(_modules(package)) - SHELLS[package] - DRIVERS - DECLARATIONS
    dotted = package.replace("/", ".")
    for shell in SHELLS[package]:
        tree = _tree(_modules(package)[shell])
        used = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                module = node.module or ""
                own = (module.split(".")[0] if node.level == 1
                       else module.split(".")[2] if module.startswith(dotted + ".") else "")
                other = module.startswith("actors.") and not module.startswith(dotted)
                if own in logic or other:  # other: another package's logic (the scenarios)
                    used.add(module)
        assert used, f"{package}/{shell}.py imports no logic module"


def test_the_convention_reader_sees_a_kind(tmp_path: Path) -> None:
    tree = ast.parse("from eica_async import Process\nclass _B(Process): ...\nclass C(_B): ...\n")
    assert _kinds(tree) == ["C", "_B"]
    assert _actor_api_imports(tree) == {"Process"}
