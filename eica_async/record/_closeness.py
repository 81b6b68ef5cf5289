"""How far apart two decoded messages are, for comparing runs made on different machines.

A replay on the machine that recorded is bit-identical. On another machine numpy
(and its BLAS) may pick other SIMD kernels for the CPU (AVX2 here, AVX-512 there),
which round the last bits differently: the same run then differs by ~1e-16 in its
floats and in nothing else. ``difference`` tells the two cases apart: the largest
float difference, scaled as ``|a - b| / max(1, |a|, |b|)`` (absolute near zero,
relative for large values), or ``None`` when the messages differ in anything that is
not a float (type, field, integer, string, flag, array shape, which values are NaN).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from .._core.messages import Message, message_fields

if TYPE_CHECKING:
    import numpy as np


def difference(a: Any, b: Any) -> float | None:
    """The largest scaled float difference between ``a`` and ``b``; None: they differ
    in structure or in a value that is not a float."""
    if type(a) is not type(b):
        return None
    if isinstance(a, float):
        return _floats(a, b)
    numpy = sys.modules.get("numpy")  # an array exists only once numpy is imported
    if numpy is not None and isinstance(a, numpy.ndarray):
        return _arrays(a, b)
    if isinstance(a, Message):
        return _all([difference(getattr(a, n), getattr(b, n)) for n in message_fields(a)])
    if isinstance(a, Mapping):
        if a.keys() != b.keys():
            return None
        return _all([difference(a[k], b[k]) for k in a])
    if isinstance(a, list | tuple):
        if len(a) != len(b):
            return None
        return _all([difference(x, y) for x, y in zip(a, b, strict=True)])
    return 0.0 if a == b else None


def _floats(a: float, b: float) -> float | None:
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else None
    if math.isinf(a) or math.isinf(b):
        return 0.0 if a == b else None
    return abs(a - b) / max(1.0, abs(a), abs(b))


def _arrays(a: np.ndarray, b: np.ndarray) -> float | None:
    import numpy as np

    if a.shape != b.shape or a.dtype != b.dtype:
        return None
    if a.dtype.kind != "f":
        return 0.0 if np.array_equal(a, b) else None
    nan = np.isnan(a)
    if not np.array_equal(nan, np.isnan(b)):
        return None
    x, y = a[~nan].astype(float), b[~nan].astype(float)
    finite = np.isfinite(x) & np.isfinite(y)
    if not np.array_equal(x[~finite], y[~finite]):
        return None
    x, y = x[finite], y[finite]
    if x.size == 0:
        return 0.0
    return float(np.max(np.abs(x - y) / np.maximum(1.0, np.maximum(np.abs(x), np.abs(y)))))


def _all(parts: list[float | None]) -> float | None:
    if any(p is None for p in parts):
        return None
    return max((p for p in parts if p is not None), default=0.0)
