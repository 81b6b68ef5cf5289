"""Recordings: write a run to MCAP, read it back, replay it and compare.

A recording is an MCAP file of every message a run published (`eica record`), read
with :func:`read_entries` (raw) and :func:`decode_entries` (messages); :func:`record`
and :func:`replay` do from Python what `eica record` and `eica replay` do. The
modules behind these names are private.

The names load on first use (PEP 562): every node imports this package (the component
registry knows the replay source), and the MCAP code with numpy cost it ~0.7 s of
start-up that a node that records nothing never needed (decision 0162).
"""

from __future__ import annotations

import typing as _typing

from .._core.lazy import lazy_names as _lazy_names

if _typing.TYPE_CHECKING:
    from ._recording import Entry, Recorder, RecordingError, decode_entries, read_entries
    from ._sessions import Replayed, diff_report, equivalent, identical, record, replay

_WHERE = {
    "Entry": "_recording", "Recorder": "_recording", "RecordingError": "_recording",
    "decode_entries": "_recording", "read_entries": "_recording",
    "Replayed": "_sessions", "diff_report": "_sessions", "equivalent": "_sessions",
    "identical": "_sessions", "record": "_sessions", "replay": "_sessions",
}

__all__ = [
    "Entry",
    "Recorder",
    "RecordingError",
    "Replayed",
    "decode_entries",
    "diff_report",
    "equivalent",
    "identical",
    "read_entries",
    "record",
    "replay",
]


__getattr__, __dir__ = _lazy_names(__name__, _WHERE, __all__)
