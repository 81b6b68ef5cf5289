"""Argument types for the command lines (``type=`` of argparse): a bad value is a usage
error naming the option ("argument --speed: expected a number > 0, got '0'"), never a
silent default or a traceback from deep inside a run."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def positive(text: str) -> float:
    """A finite number > 0 (durations, speeds, rates)."""
    return _number(text, lambda v: v > 0, "a number > 0")


def non_negative(text: str) -> float:
    """A finite number >= 0 (delays, tolerances)."""
    return _number(text, lambda v: v >= 0, "a number >= 0")


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def _number(text: str, ok: Callable[[float], bool], expected: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not math.isfinite(value) or not ok(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value
