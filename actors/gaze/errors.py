"""The gaze core's errors, both under the runtime's root `EicaError`.

EicaError
├── InvalidParameter   a parameter dataclass got a value outside its domain (the runtime's,
│                      with its `require`, re-exported here)
└── GazeInputError     a call got an array of the wrong shape or kind
"""

from __future__ import annotations

from eica_async import EicaError, InvalidParameter, require

__all__ = ["GazeInputError", "InvalidParameter", "require"]


class GazeInputError(EicaError):
    """An input array of the wrong shape, or otherwise unusable as a whole."""
