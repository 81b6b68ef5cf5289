"""The installed distributions' entry points, read once per process.

``importlib.metadata.entry_points(group=...)`` reads every distribution's metadata on each
call: a node asked four times (commands, components, messages, transports), a few tenths
of a second each under load, all before its actors could start.
"""

from __future__ import annotations

import functools
from importlib.metadata import EntryPoint, entry_points


@functools.cache
def _everything() -> tuple[EntryPoint, ...]:
    found = entry_points()  # one read of every distribution's metadata
    return tuple(ep for group in sorted(found.groups) for ep in found.select(group=group))


def of(group: str) -> tuple[EntryPoint, ...]:
    """The entry points of ``group``, in the order of the installed distributions."""
    return tuple(ep for ep in _everything() if ep.group == group)


def refresh() -> None:
    """Forget what was read (after installing a distribution into this process's path)."""
    _everything.cache_clear()
