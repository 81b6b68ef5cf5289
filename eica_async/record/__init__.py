"""Recordings: write a run to MCAP, read it back, replay it and compare.

A recording is an MCAP file of every message a run published (`eica record`), read
with :func:`read_entries` (raw) and :func:`decode_entries` (messages); :func:`record`
and :func:`replay` do from Python what `eica record` and `eica replay` do. The
modules behind these names are private.
"""

from ._recording import Entry, Recorder, RecordingError, decode_entries, read_entries
from ._sessions import Replayed, diff_report, equivalent, identical, record, replay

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
