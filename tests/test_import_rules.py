"""The packages' import rules, read from the source (every import, lazy ones inside
functions and ``TYPE_CHECKING`` blocks included), and one class per concept.

- ``actors/robovie`` (the robot) never imports ``actors/gaze`` (one application on it):
  the executer publishes joint states, Robot-Head turns them into the head's pose.
- ``eica_async`` (the runtime) never imports ``transports`` nor ``actors``: it finds
  both through entry points.
- ``actors``, ``transports`` and ``examples`` import only the runtime's public API: the
  names in the ``__all__`` of ``eica_async`` and its public modules, never a private
  module (a leading underscore: ``eica_async._core``, ``eica_async.record._sessions``).
- ``eica_async``'s code (not its docstrings and comments) names no transport kind (an
  ``eica.transports`` entry point): it asks the transport class instead (decision 0144).
- One ``HeadPose`` and one ``JointState`` class in the product code.
"""

from __future__ import annotations

import ast
import re
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _module_of(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _from(node: ast.ImportFrom, package: list[str]) -> list[str]:
    """The absolute module of ``from X import a, b``, and X.a, X.b ("from actors import
    gaze" imports actors.gaze)."""
    if node.level:
        base = package[:len(package) - node.level + 1]
        module = ".".join([*base, node.module] if node.module else base)
    else:
        module = node.module or ""
    return [module, *(f"{module}.{alias.name}" for alias in node.names)]


def _imports(path: Path) -> Iterator[tuple[int, str]]:
    """(line, absolute module) of every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    here = _module_of(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            for module in _from(node, package):
                yield node.lineno, module


def _offences(package: str, forbidden: tuple[str, ...]) -> list[str]:
    return [f"{p.relative_to(ROOT)}:{line}: imports {module}"
            for p in _sources(package) for line, module in _imports(p)
            if any(module == f or module.startswith(f + ".") for f in forbidden)]


@pytest.mark.parametrize(("package", "forbidden"), [
    ("actors/robovie", ("actors.gaze",)),
    ("eica_async", ("transports", "actors")),
])
def test_import_rules(package: str, forbidden: tuple[str, ...]) -> None:
    assert _sources(package), package
    assert _offences(package, forbidden) == []


def _is_private(module: str) -> bool:
    parts = module.split(".")
    return parts[0] == "eica_async" and any(p.startswith("_") and not p.startswith("__")
                                            for p in parts[1:])


def _public_modules() -> dict[str, set[str]]:
    """Each public module of eica_async and the names in its ``__all__``."""
    out: dict[str, set[str]] = {}
    for p in _sources("eica_async"):
        module = _module_of(p)
        if _is_private(module) or p.name == "__main__.py":
            continue
        names = {"*"}  # no __all__ (eica_async.native re-exports the extension's names)
        for node in ast.parse(p.read_text(encoding="utf-8")).body:
            if (isinstance(node, ast.Assign) and isinstance(node.value, ast.List)
                    and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets)):
                names = {e.value for e in node.value.elts if isinstance(e, ast.Constant)}
        out[module] = names
    return out


def _reaches_past_the_public_api(package: str) -> list[str]:
    public = _public_modules()
    bad = []
    for p in _sources(package):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found = [(a.name, "") for a in node.names if a.name.startswith("eica_async")]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module and (
                    node.module == "eica_async" or node.module.startswith("eica_async.")):
                found = [(node.module, a.name) for a in node.names]
            else:
                continue
            for module, name in found:
                if _is_private(module) or module not in public:
                    bad.append(f"{p.relative_to(ROOT)}:{node.lineno}: {module} is private")
                elif (name and "*" not in public[module] and name not in public[module]
                      and f"{module}.{name}" not in public):
                    bad.append(f"{p.relative_to(ROOT)}:{node.lineno}: {module}.{name} "
                               "is not in its __all__")
    return bad


@pytest.mark.parametrize("package", ["actors", "transports", "examples"])
def test_the_application_uses_only_the_public_api(package: str) -> None:
    assert _sources(package), package
    assert _reaches_past_the_public_api(package) == []


def test_the_public_api_rule_sees_a_private_import(tmp_path: Path) -> None:
    public = _public_modules()
    assert {"eica_async", "eica_async.record", "eica_async.commands", "eica_async.lowlevel",
            "eica_async.native"} <= set(public)
    assert "Process" in public["eica_async"]
    assert _is_private("eica_async._core.node") and _is_private("eica_async.record._replay")
    assert _is_private("eica_async._native") and not _is_private("eica_async.record")


def test_the_rule_reader_sees_relative_and_lazy_imports(tmp_path: Path) -> None:
    # the reader itself: a rule that finds nothing must be because there is nothing
    hits = {m for _, m in _imports(ROOT / "actors" / "gaze" / "perception.py")}
    assert "actors.robovie.topics" in hits      # absolute
    assert "actors.gaze.topics" in hits         # relative (from .topics import ...)
    bench = ROOT / "eica_async" / "_cli" / "bench.py"
    assert "eica_async._core.swarm" in {m for _, m in _imports(bench)}


def _classes(name: str) -> list[str]:
    return [f"{p.relative_to(ROOT)}:{node.lineno}"
            for package in ("eica_async", "actors", "transports")
            for p in _sources(package)
            for node in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
            if isinstance(node, ast.ClassDef) and node.name == name]


@pytest.mark.parametrize("name", ["HeadPose", "JointState"])
def test_one_class_per_concept(name: str) -> None:
    assert len(_classes(name)) == 1, _classes(name)


def _import_time_imports(path: Path) -> Iterator[str]:
    """The modules ``path`` imports when it is imported: its module-level statements, not
    function bodies nor ``if TYPE_CHECKING:`` blocks."""
    here = _module_of(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]

    def walk(body: list[ast.stmt]) -> Iterator[str]:
        for node in body:
            if isinstance(node, ast.If):
                test = node.test
                if isinstance(test, ast.Name) and test.id == "TYPE_CHECKING":
                    yield from walk(node.orelse)
                    continue
                yield from walk(node.body)
                yield from walk(node.orelse)
            elif isinstance(node, ast.Try):
                for block in (node.body, node.orelse, node.finalbody,
                              *(h.body for h in node.handlers)):
                    yield from walk(block)
            elif isinstance(node, ast.Import):
                yield from (alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                yield from _from(node, package)

    yield from walk(ast.parse(path.read_text(encoding="utf-8")).body)


def test_the_runtime_has_no_import_circles() -> None:
    modules = {_module_of(p): p for p in _sources("eica_async")}
    deps = {m: sorted({d for d in _import_time_imports(p) if d in modules and d != m})
            for m, p in modules.items()}
    for m in deps:  # importing a package imports its __init__ first; that is no circle
        deps[m] = [d for d in deps[m] if not m.startswith(d + ".")]
    circles: list[list[str]] = []
    state: dict[str, int] = {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in deps[m]:
            if state.get(d) == 1:
                circles.append([*stack[stack.index(d):], d])
            elif d not in state:
                visit(d, [*stack, d])
        state[m] = 2

    for m in sorted(deps):
        if m not in state:
            visit(m, [m])
    assert circles == []


def _transport_kinds() -> list[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    return sorted(project["entry-points"]["eica.transports"])


def _words_in_code(source: str) -> Iterator[tuple[int, str]]:
    """(line, text) of every string and name in ``source``'s code: docstrings (any string
    standing alone as a statement) and comments are left out, f-strings' parts are in."""
    tree = ast.parse(source)
    prose = {id(n.value) for n in ast.walk(tree)
             if isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            if id(node) not in prose:
                yield node.lineno, node.value
        elif isinstance(node, ast.Name):
            yield node.lineno, node.id
        elif isinstance(node, ast.Attribute):
            yield node.lineno, node.attr
        elif isinstance(node, ast.arg | ast.keyword) and node.arg:
            yield node.lineno, node.arg
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            yield node.lineno, node.name
        elif isinstance(node, ast.alias):
            yield node.lineno, node.asname or node.name


def _kind_names(path: Path, kinds: list[str], root: Path = ROOT) -> list[str]:
    # whole words: "zenoh" and "transport.zenoh" are names, "inproc_msgs_per_s" is not
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, kinds)) + r")\b")
    return sorted(f"{path.relative_to(root)}:{line}: {text!r}"
                  for line, text in _words_in_code(path.read_text(encoding="utf-8"))
                  if pattern.search(text))


def test_the_runtime_names_no_transport_kind() -> None:
    kinds = _transport_kinds()
    assert {"inproc", "zenoh"} <= set(kinds)
    assert [hit for p in _sources("eica_async") for hit in _kind_names(p, kinds)] == []


def test_the_kind_name_reader_sees_code_not_prose(tmp_path: Path) -> None:
    sample = tmp_path / "sample.py"
    sample.write_text('''"""Talks zenoh (a docstring)."""
import os  # over zenoh (a comment)


def f(config):
    """zenoh again"""
    where = config.transport.zenoh
    return f"over {where} and {'inproc'}", "transport.zenoh.connect", os.sep
''', encoding="utf-8")
    hits = _kind_names(sample, ["inproc", "zenoh"], tmp_path)
    assert hits == ["sample.py:7: 'zenoh'", "sample.py:8: 'inproc'",
                    "sample.py:8: 'transport.zenoh.connect'"], hits
