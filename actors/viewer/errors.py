"""Errors of the viewer and the replay tools."""

from __future__ import annotations

from eica_async import EicaError


class ViewerError(EicaError):
    """A recording or run that cannot be shown or measured (names what is missing)."""
