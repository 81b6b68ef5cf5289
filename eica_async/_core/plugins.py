"""The installed distributions' entry points, read once per process.

``importlib.metadata.entry_points(group=...)`` reads every distribution's metadata on each
call: a node asked four times (commands, components, messages, transports), a few tenths
of a second each under load, all before its actors could start.

Importing ``importlib.metadata`` itself (with ``email``, ``zipfile``, ``csv``...) was then
most of what was left: ~0.1 s of every launcher's start-up on a loaded machine
(decision 0165). So the common layout, directories on ``sys.path`` holding
``*.dist-info`` / ``*.egg-info`` folders, is read here directly, with the rules
``importlib.metadata`` follows for it (the same distributions in the same order, the
first of a name on the path winning, the same ``entry_points.txt`` syntax); a path
entry that is a file (a zip) or an egg, or a distribution finder on ``sys.meta_path``
besides the standard one, is left to ``importlib.metadata``.
"""

from __future__ import annotations

import functools
import importlib
import os
import re
import sys
from typing import Any

#: ``importlib.metadata.EntryPoint``'s value pattern: ``module[:attr.attr] [extras]``
_VALUE = re.compile(r"(?P<module>[\w.]+)\s*(:\s*(?P<attr>[\w.]+)\s*)?((?P<extras>\[.*\])\s*)?$")
#: the finders whose distributions are the ``sys.path`` folders read here
_STANDARD_FINDERS = ("PathFinder", "BuiltinImporter", "FrozenImporter", "DistutilsMetaFinder")


class Entry:
    """One entry point: what ``importlib.metadata.EntryPoint`` offers that eica uses."""

    __slots__ = ("group", "name", "value")

    def __init__(self, name: str, value: str, group: str) -> None:
        self.name, self.value, self.group = name, value, group

    def load(self) -> Any:
        """The object the entry point names (its module imported)."""
        match = _VALUE.match(self.value)
        if match is None:
            raise ValueError(f"entry point {self.group}/{self.name}: malformed value "
                             f"{self.value!r} (expected module:attribute)")
        obj: Any = importlib.import_module(match.group("module"))
        for part in filter(None, (match.group("attr") or "").split(".")):
            obj = getattr(obj, part)
        return obj

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Entry)
                and (self.name, self.value, self.group) == (other.name, other.value, other.group))

    def __hash__(self) -> int:
        return hash((self.name, self.value, self.group))

    def __repr__(self) -> str:
        return f"Entry(name={self.name!r}, value={self.value!r}, group={self.group!r})"


@functools.cache
def _everything() -> tuple[Entry, ...]:
    found = _read_path()
    if found is None:
        found = _read_metadata()
    # As importlib.metadata groups them: by group, each in the distributions' order.
    return tuple(sorted(found, key=lambda e: e.group))


def of(group: str) -> tuple[Entry, ...]:
    """The entry points of ``group``, in the order of the installed distributions."""
    return tuple(ep for ep in _everything() if ep.group == group)


def refresh() -> None:
    """Forget what was read (after installing a distribution into this process's path)."""
    _everything.cache_clear()


def _read_metadata() -> list[Entry]:
    from importlib.metadata import entry_points

    found = entry_points()  # one read of every distribution's metadata
    return [Entry(ep.name, ep.value, ep.group)
            for group in found.groups for ep in found.select(group=group)]


def _read_path() -> list[Entry] | None:
    """Every distribution's entry points from the folders on ``sys.path``, or None when
    this process finds distributions some other way too."""
    if any(getattr(f, "find_distributions", None) is not None
           and getattr(f, "__name__", type(f).__name__) not in _STANDARD_FINDERS
           for f in sys.meta_path):
        return None
    seen: set[str] = set()
    out: list[Entry] = []
    for root in sys.path:
        where = root or "."
        if root.endswith(".egg") or os.path.isfile(where):
            return None
        try:
            children = os.listdir(where)
        except OSError:
            continue
        for child in children:
            low = child.lower()
            if not low.endswith((".dist-info", ".egg-info")):
                continue
            name = _normalize(low.rpartition(".")[0].partition("-")[0])
            if name in seen:  # an earlier one of that name shadows it
                continue
            seen.add(name)
            out.extend(_parse(os.path.join(where, child, "entry_points.txt")))
    return out


def _normalize(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower().replace("-", "_")


def _parse(path: str) -> list[Entry]:
    """``entry_points.txt``: ``[group]`` lines, then ``name = value`` lines (blank lines
    and ``#`` comments skipped), as ``importlib.metadata`` reads it."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError):  # no entry points (or a folder, not metadata)
        return []
    out: list[Entry] = []
    group: str | None = None
    for line in map(str.strip, text.splitlines()):
        if not line or line.startswith("#"):
            continue
        if line.startswith("[") and line.endswith("]"):
            group = line.strip("[]")
            continue
        if group is None:
            continue
        name, sep, value = line.partition("=")
        if sep:
            out.append(Entry(name.strip(), value.strip(), group))
    return out
