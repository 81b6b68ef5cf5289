"""The parameter reference: every config key with its type, default, unit and meaning, read
from the dataclasses that check it, so the documentation cannot drift from the code.

``eica params`` prints it; ``docs/parameters.md`` is its output (a test keeps it current).
The meaning of a field is the ``#:`` comment block above it, the string after it, or the
``#`` comment on its line;
a ``[choice: ...]`` inside says why we picked a value where the paper is silent. A leading
``s:``, ``m:``, ``deg:`` ... gives the unit; otherwise the name's suffix does (``_s``, ``_hz``).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import os
import re
import textwrap
import typing
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from .._core.actor import Actor
from .._core.config import (
    ActorSpec,
    ChannelSpec,
    ClockSpec,
    IntegratorSpec,
    SchedulingSpec,
    SupervisionSpec,
    SwarmSpec,
    TransportSpec,
)
from .._core.registry import ComponentRegistry
from .._core.transport import default_kind, kinds, transport_class

#: the project's own packages: kinds installed from elsewhere are their authors' to document
OWN_PACKAGES = ("eica_async", "actors", "transports")

RUNTIME_SECTIONS: tuple[tuple[str, type], ...] = (
    ("swarm", SwarmSpec), ("clock", ClockSpec), ("transport", TransportSpec),
    ("scheduling", SchedulingSpec), ("supervision", SupervisionSpec),
    ("integrator", IntegratorSpec), ("integrator.channels.NAME", ChannelSpec),
    ("actors[i]", ActorSpec),
)

_ROOT = str(Path(__file__).resolve().parents[2]) + os.sep
_UNIT_PREFIX = re.compile(r"^([A-Za-z%/°^0-9]{1,8}):\s+")
_SUFFIX_UNITS = (("_db_per_s", "dB/s"), ("_deg_per_s", "deg/s"), ("_rad_per_s", "rad/s"),
                 ("_m_per_s", "m/s"), ("_per_s", "1/s"), ("_ms", "ms"), ("_s", "s"),
                 ("_hz", "Hz"), ("_deg", "deg"), ("_rad", "rad"), ("_mm", "mm"), ("_m", "m"),
                 ("_db", "dB"))
_CHOICE = re.compile(r"\[choice:?\s*(.*?)\]\s*$", re.S)


@dataclasses.dataclass(frozen=True, slots=True)
class Param:
    key: str
    type: str
    default: str
    unit: str
    meaning: str
    choice: str


def _comments(cls: type) -> dict[str, str]:
    """Field name -> its comment: the ``#:`` lines above it, the string right after it (an
    attribute docstring), or the ``#`` comment on its line."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    lines = source.splitlines()
    body = ast.parse(source).body[0]
    assert isinstance(body, ast.ClassDef)
    out: dict[str, str] = {}
    for i, node in enumerate(body.body):
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        above: list[str] = []
        j = node.lineno - 2
        while j >= 0 and lines[j].strip().startswith("#:"):
            above.insert(0, lines[j].strip()[2:].strip())
            j -= 1
        after = body.body[i + 1] if i + 1 < len(body.body) else None
        if above:
            text = " ".join(above)
        elif (isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
              and isinstance(after.value.value, str)):
            text = after.value.value
        else:
            _, _, text = lines[node.lineno - 1].partition("  # ")
        out[node.target.id] = " ".join(text.split())
    return out


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return " | ".join(repr(a).replace("'", '"') for a in typing.get_args(tp))
    if origin is typing.Union or type(tp).__name__ == "UnionType":
        return " | ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is not None:
        args = ", ".join("..." if a is Ellipsis else _type_name(a) for a in typing.get_args(tp))
        return f"{getattr(origin, '__name__', str(origin))}[{args}]"
    if tp is type(None):
        return "none"
    return getattr(tp, "__name__", str(tp).replace("typing.", ""))


def _value(v: Any) -> str:
    """A default as it would be written in TOML."""
    if v is None:
        return "(none)"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        if v.startswith(_ROOT):  # a file of this checkout: where it is in any checkout
            v = v[len(_ROOT):]
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, float):
        return f"{v:.6g}"
    return repr(v)


def _unit(key: str, text: str) -> tuple[str, str]:
    m = _UNIT_PREFIX.match(text)
    if m:
        return m.group(1), text[m.end():]
    for suffix, unit in _SUFFIX_UNITS:
        if key.endswith(suffix):
            return unit, text
    return "", text


def params_of(cls: type, prefix: str = "") -> Iterator[Param]:
    """The fields of a parameter dataclass, nested dataclasses expanded as ``outer.inner``."""
    hints = typing.get_type_hints(cls)
    comments = _comments(cls)
    for f in dataclasses.fields(cls):
        if f.name.startswith("_") or not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = dataclasses.MISSING
        if dataclasses.is_dataclass(default) and not isinstance(default, type):
            yield from params_of(type(default), f"{prefix}{f.name}.")
            continue
        text = comments.get(f.name, "")
        choice = ""
        m = _CHOICE.search(text)
        if m:
            choice, text = " ".join(m.group(1).split()), text[:m.start()].strip()
        unit, text = _unit(f.name, text)
        yield Param(key=prefix + f.name, type=_type_name(hints.get(f.name, f.type)),
                    default="(required)" if default is dataclasses.MISSING else _value(default),
                    unit=unit, meaning=" ".join(text.split()), choice=choice)


def _section(title: str, cls: type, where: str = "") -> list[str]:
    out = [f"### `{title}`" + (f" ({where})" if where else ""), ""]
    doc = inspect.getdoc(cls)
    if doc and not doc.startswith(cls.__name__ + "("):  # not the dataclass's generated one
        out += [doc.split("\n\n")[0].replace("\n", " "), ""]
    rows = list(params_of(cls))
    if not rows:
        return [*out, "No parameters.", ""]
    for p in rows:
        head = f"- **`{p.key}`** ({p.type}"
        head += f", {p.unit}" if p.unit else ""
        head += f"; default {p.default})"
        body = f": {p.meaning}" if p.meaning else ""
        if p.choice:
            body += f" *Our choice:* {p.choice}"
        out.append(head + body)
    return [*out, ""]


def _transport_sections() -> list[str]:
    """``[transport]``: its ``kind``, then each installed transport's own settings table
    (from the transport's ``Settings`` dataclass: the runtime names none of them)."""
    known = kinds()
    meaning = _comments(TransportSpec).get("kind", "")
    out = ["### `[transport]`", "", f'- **`kind`** (str, one of the installed: '
           f'{", ".join(known)}; default "{default_kind()}"): {meaning}', ""]
    for kind in known:
        cls = transport_class(kind)
        if cls.__module__.split(".")[0] not in OWN_PACKAGES:
            continue
        where = f"{cls.__module__}.{cls.__qualname__}"
        if cls.Settings is None:
            out += [f"### `[transport.{kind}]` ({where})", "", "No parameters.", ""]
        else:
            out += _section(f"[transport.{kind}]", cls.Settings, where)
    return out


def own_kinds(registry: ComponentRegistry) -> list[tuple[str, type[Actor]]]:
    """(kind, actor class) of every registered kind this project ships."""
    kinds = []
    for name in registry.names():
        cls = registry.get(name)
        if cls is not None and cls.__module__.split(".")[0] in OWN_PACKAGES:
            kinds.append((name, cls))
    return kinds


def reference(registry: ComponentRegistry, kinds: Iterable[str] | None = None) -> str:
    """The reference as Markdown: the runtime's sections, then each kind's ``params``."""
    wanted = None if kinds is None else set(kinds)
    lines: list[str] = []
    if wanted is None:
        lines += ["# Parameter reference", "",
                  "Generated from the parameter dataclasses by `eica params` (do not edit: "
                  "`eica params > docs/parameters.md`; `tests/core/test_paramref.py` fails "
                  "when it is stale). Each entry: key (type, unit; default): meaning. "
                  "*Our choice* marks a value the paper does not give, with the reason.", "",
                  "## Runtime sections", ""]
        for title, cls in RUNTIME_SECTIONS:
            lines += _transport_sections() if cls is TransportSpec else _section(f"[{title}]",
                                                                                 cls)
        lines += ["## Component kinds", "",
                  "The `params` table of an actor (`[[actors]]`, or a component under "
                  "`gaze.setup`) of each kind.", ""]
    for name, cls in own_kinds(registry) if wanted is None else [
            (n, c) for n in sorted(wanted) if (c := registry.get(n)) is not None]:
        lines += _section(name, cls.Params, f"{cls.__module__}.{cls.__qualname__}")
    return "\n".join(lines).rstrip() + "\n"
